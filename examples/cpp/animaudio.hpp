// animaudio.hpp: a header-only C++17 wrapper over animaudio's C interface
// (animaudio.h, in examples/c/; put both directories on the include path).
//
// - RAII: `animaudio::Engine` owns the control side and `animaudio::Renderer` the
//   audio side; both are move-only and destroy their C object when they go.
// - Names are `std::string_view` (the C interface takes pointer and length, so
//   nothing is copied or NUL-terminated).
// - Control-thread calls throw `animaudio::Error` (its status and message) on
//   failure. The audio thread's `Renderer::render` is `noexcept` and returns the
//   status: it never allocates, locks, blocks or throws.
// - Programs, instances, parameters and triggers are the C value handles
//   (`AnimaudioProgram`, `AnimaudioInstance`, ...): copy them freely; a stale one is
//   refused with `ANIMAUDIO_ERROR_STALE_HANDLE`, never undefined behaviour.
//
// The thread rules are the C header's: an Engine is used by one thread at a time
// (the control thread), its Renderer by the audio thread.
#ifndef ANIMAUDIO_HPP
#define ANIMAUDIO_HPP

#include "animaudio.h"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace animaudio {

// A failed call: its status code and animaudio's message.
class Error : public std::runtime_error {
  public:
    Error(AnimaudioStatus status, const char *message)
        : std::runtime_error(std::string(animaudio_status_name(status)) + ": " + message),
          status_(status) {}

    AnimaudioStatus status() const noexcept { return status_; }

  private:
    AnimaudioStatus status_;
};

namespace detail {
inline void check(AnimaudioStatus status) {
    if (status != ANIMAUDIO_OK) {
        throw Error(status, animaudio_last_error());
    }
}
} // namespace detail

// The audio side: move it to the audio thread.
class Renderer {
  public:
    Renderer() noexcept = default;
    explicit Renderer(AnimaudioRenderer *raw) noexcept : raw_(raw) {}
    Renderer(Renderer &&other) noexcept : raw_(std::exchange(other.raw_, nullptr)) {}
    Renderer &operator=(Renderer &&other) noexcept {
        if (this != &other) {
            animaudio_renderer_destroy(raw_);
            raw_ = std::exchange(other.raw_, nullptr);
        }
        return *this;
    }
    Renderer(const Renderer &) = delete;
    Renderer &operator=(const Renderer &) = delete;
    // Frees the instances still playing: not inside the audio callback.
    ~Renderer() { animaudio_renderer_destroy(raw_); }

    // Render `frames` frames of interleaved stereo into `out` (2 * frames floats).
    // Real-time safe.
    AnimaudioStatus render(float *out, std::size_t frames) noexcept {
        return animaudio_render(raw_, out, frames);
    }

    // Frames rendered so far.
    std::uint64_t frames_rendered() const noexcept {
        return animaudio_renderer_frames_rendered(raw_);
    }

    AnimaudioRenderer *get() const noexcept { return raw_; }

  private:
    AnimaudioRenderer *raw_ = nullptr;
};

// How to start an instance (the C options, with a seed that is set or not).
struct StartOptions {
    AnimaudioStartOptions raw = animaudio_start_options_default();
    std::vector<AnimaudioParamValue> params;

    StartOptions &seed(std::uint64_t s) {
        raw.seed = s;
        raw.use_seed = 1;
        return *this;
    }
    StartOptions &gain(float g) {
        raw.gain = g;
        return *this;
    }
    StartOptions &fade_in(double seconds) {
        raw.fade_in_s = seconds;
        return *this;
    }
    StartOptions &priority(int p) {
        raw.priority = p;
        return *this;
    }
    StartOptions &param(AnimaudioParam p, double value) {
        params.push_back(AnimaudioParamValue{p, value});
        return *this;
    }
};

// The control side: owned by the game (control) thread.
class Engine {
  public:
    // Create an engine; take its renderer with `take_renderer()`.
    explicit Engine(const AnimaudioSettings &settings = animaudio_settings_default()) {
        AnimaudioRenderer *renderer = nullptr;
        detail::check(animaudio_engine_create(&settings, &raw_, &renderer));
        renderer_ = Renderer(renderer);
    }
    Engine(Engine &&other) noexcept
        : raw_(std::exchange(other.raw_, nullptr)), renderer_(std::move(other.renderer_)) {}
    Engine &operator=(Engine &&other) noexcept {
        if (this != &other) {
            animaudio_engine_destroy(raw_);
            raw_ = std::exchange(other.raw_, nullptr);
            renderer_ = std::move(other.renderer_);
        }
        return *this;
    }
    Engine(const Engine &) = delete;
    Engine &operator=(const Engine &) = delete;
    ~Engine() { animaudio_engine_destroy(raw_); }

    // The renderer, once (afterwards an empty one, whose calls are refused).
    Renderer take_renderer() noexcept { return std::move(renderer_); }

    AnimaudioProgram load_behavior_file(std::string_view path, std::uint8_t priority = 0) {
        AnimaudioProgram p;
        detail::check(
            animaudio_load_behavior_file(raw_, path.data(), path.size(), priority, &p));
        return p;
    }

    // TOML text, and the directory its relative `bank` is resolved against.
    AnimaudioProgram load_behavior_memory(std::string_view toml, std::string_view base_dir,
                                          std::uint8_t priority = 0) {
        AnimaudioProgram p;
        detail::check(animaudio_load_behavior_memory(raw_, toml.data(), toml.size(),
                                                     base_dir.data(), base_dir.size(),
                                                     priority, &p));
        return p;
    }

    // A bundle (what `animaudio export` writes): opened from a file, checked
    // byte for byte, held by the engine.
    AnimaudioBundle open_bundle_file(std::string_view path) {
        AnimaudioBundle b;
        detail::check(animaudio_open_bundle_file(raw_, path.data(), path.size(), &b));
        return b;
    }

    // A bundle the game read itself; the bytes are copied. `name` names it in errors.
    AnimaudioBundle open_bundle_memory(const void *bytes, std::size_t len,
                                       std::string_view name = "<memory>") {
        AnimaudioBundle b;
        detail::check(animaudio_open_bundle_memory(raw_, static_cast<const std::uint8_t *>(bytes),
                                                   len, name.data(), name.size(), &b));
        return b;
    }

    // The names of a bundle's behaviours, in its order.
    std::vector<std::string> bundle_behaviors(AnimaudioBundle bundle) {
        std::size_t count = 0;
        detail::check(animaudio_bundle_behavior_count(raw_, bundle, &count));
        std::vector<std::string> names;
        names.reserve(count);
        for (std::size_t i = 0; i < count; i++) {
            const char *name = nullptr;
            std::size_t len = 0;
            detail::check(animaudio_bundle_behavior_name(raw_, bundle, i, &name, &len));
            names.emplace_back(name, len);
        }
        return names;
    }

    // One of a bundle's behaviours as a program: its clips decoded as they play
    // (ANIMAUDIO_DECODING_STREAMING) or decoded now (ANIMAUDIO_DECODING_UP_FRONT:
    // the same output, cheaper to play, four bytes per sample).
    AnimaudioProgram load_bundle_behavior(AnimaudioBundle bundle, std::string_view name,
                                          std::uint8_t priority = 0,
                                          AnimaudioDecoding decoding = ANIMAUDIO_DECODING_STREAMING) {
        AnimaudioProgram p;
        detail::check(animaudio_load_bundle_behavior_with(raw_, bundle, name.data(), name.size(),
                                                          priority, decoding, &p));
        return p;
    }

    // Let go of a bundle; programs loaded from it play on. Its handle is stale after.
    void close_bundle(AnimaudioBundle bundle) {
        detail::check(animaudio_bundle_close(raw_, bundle));
    }

    AnimaudioParam param(AnimaudioProgram program, std::string_view name) {
        AnimaudioParam id;
        detail::check(animaudio_param_id(raw_, program, name.data(), name.size(), &id));
        return id;
    }

    AnimaudioTrigger trigger(AnimaudioProgram program, std::string_view name) {
        AnimaudioTrigger id;
        detail::check(animaudio_trigger_id(raw_, program, name.data(), name.size(), &id));
        return id;
    }

    AnimaudioInstance start(AnimaudioProgram program, const StartOptions &options = {},
                            std::uint64_t frame = 0) {
        AnimaudioStartOptions raw = options.raw;
        raw.params = options.params.data();
        raw.params_len = options.params.size();
        AnimaudioInstance h;
        detail::check(animaudio_start_at(raw_, program, &raw, frame, &h));
        return h;
    }

    void stop(AnimaudioInstance h, AnimaudioStopMode mode = ANIMAUDIO_STOP_FADE,
              double seconds = 0.1) {
        detail::check(animaudio_stop(raw_, h, mode, seconds));
    }

    void set_param(AnimaudioInstance h, AnimaudioParam p, double value, double ramp_s = 0.0,
                   std::uint64_t frame = 0) {
        detail::check(animaudio_set_param_at(raw_, h, p, value, ramp_s, frame));
    }

    void fire(AnimaudioInstance h, AnimaudioTrigger t, double intensity = 1.0,
              std::uint64_t frame = 0) {
        detail::check(animaudio_trigger_at(raw_, h, t, frame, intensity));
    }

    void set_gain(AnimaudioInstance h, float gain, double ramp_s = 0.0) {
        detail::check(animaudio_set_gain(raw_, h, gain, ramp_s));
    }

    void set_master_gain(float gain, double ramp_s = 0.0) {
        detail::check(animaudio_set_master_gain(raw_, gain, ramp_s));
    }

    bool is_alive(AnimaudioInstance h) const { return animaudio_is_alive(raw_, h) != 0; }

    // Events since the last call (call once per game frame: it also frees, here,
    // the memory of finished instances).
    std::vector<AnimaudioEvent> poll_events() {
        std::vector<AnimaudioEvent> all;
        AnimaudioEvent batch[32];
        std::size_t n = 0;
        do {
            detail::check(animaudio_poll_events(raw_, batch, 32, &n));
            all.insert(all.end(), batch, batch + n);
        } while (n == 32);
        return all;
    }

    std::uint64_t frames_rendered() const {
        std::uint64_t frames = 0;
        detail::check(animaudio_frames_rendered(raw_, &frames));
        return frames;
    }

    AnimaudioStats stats() const {
        AnimaudioStats s;
        detail::check(animaudio_stats(raw_, &s));
        return s;
    }

    AnimaudioEngine *get() const noexcept { return raw_; }

  private:
    AnimaudioEngine *raw_ = nullptr;
    Renderer renderer_;
};

} // namespace animaudio

#endif // ANIMAUDIO_HPP
