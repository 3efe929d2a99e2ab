// A small C++ example over animaudio.hpp: an audio thread owns the Renderer and
// pulls 256-frame blocks in real time; the game thread, at 60 Hz, revs the car
// and schedules explosions a few milliseconds ahead, sample-accurately. It also
// shows the error path: a behaviour with a mistake, and a stale handle.
//
//   cargo rustc --release --lib --no-default-features --features capi --crate-type staticlib,cdylib
//   g++ -std=c++17 -O2 -I examples/c -I examples/cpp examples/cpp/explosions.cpp
//       -L target/release -lanimaudio -Wl,-rpath,target/release -lpthread -o explosions
//   ./explosions .
#include "animaudio.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

int main(int argc, char **argv) {
    const std::string root = argc > 1 ? argv[1] : ".";
    try {
        AnimaudioSettings settings = animaudio_settings_default();
        settings.max_instances = 32;
        animaudio::Engine engine(settings);

        // Control thread: load, look names up once, start.
        AnimaudioProgram car = engine.load_behavior_file(root + "/behaviors/car_engine.toml", 10);
        AnimaudioProgram boom = engine.load_behavior_file(root + "/behaviors/explosion.toml", 20);
        AnimaudioParam rpm = engine.param(car, "rpm");
        AnimaudioParam distance = engine.param(boom, "distance");
        AnimaudioTrigger hit = engine.trigger(boom, "hit");
        AnimaudioInstance engine_sound =
            engine.start(car, animaudio::StartOptions().seed(1).param(rpm, 900.0));
        AnimaudioInstance blasts =
            engine.start(boom, animaudio::StartOptions().seed(2).param(distance, 0.3));

        // A mistake in a behaviour is an exception naming the line and field.
        try {
            engine.load_behavior_memory("algorithm = \"crossfader\"\nbank = \".\"\n"
                                        "[crossfader]\ndrive = \"rpm\"\n",
                                        root);
        } catch (const animaudio::Error &e) {
            std::printf("refused, as it should be:\n  %s\n", e.what());
        }

        // Audio thread: owns the renderer; never allocates, locks or throws.
        std::atomic<bool> running{true};
        std::atomic<float> peak{0.0f};
        std::thread audio([renderer = engine.take_renderer(), &running, &peak]() mutable {
            std::vector<float> block(2 * 256);
            auto next = std::chrono::steady_clock::now();
            while (running.load()) {
                if (renderer.render(block.data(), 256) != ANIMAUDIO_OK) {
                    return;
                }
                float p = peak.load();
                for (float s : block) {
                    p = std::fabs(s) > p ? std::fabs(s) : p;
                }
                peak.store(p);
                next += std::chrono::microseconds(5333); // 256 frames at 48 kHz
                std::this_thread::sleep_until(next);
            }
        });

        // Game thread at 60 Hz for two seconds.
        for (int frame = 0; frame < 120; frame++) {
            double t = frame / 60.0;
            engine.set_param(engine_sound, rpm, 900.0 + 2500.0 * t, 1.0 / 60.0);
            if (frame == 30 || frame == 80) {
                // 50 ms ahead of the audio clock: lands on its exact sample.
                engine.fire(blasts, hit, frame == 30 ? 1.0 : 0.5,
                            engine.frames_rendered() + 2400);
            }
            for (const AnimaudioEvent &e : engine.poll_events()) {
                std::printf("%.2f s: event %u on slot %u\n", t, e.kind, e.instance.slot);
            }
            std::this_thread::sleep_for(std::chrono::microseconds(16667));
        }
        engine.stop(engine_sound, ANIMAUDIO_STOP_IMMEDIATE);
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        engine.poll_events();
        try {
            engine.set_param(engine_sound, rpm, 3000.0);
        } catch (const animaudio::Error &e) {
            std::printf("after it finished, its handle is stale:\n  %s\n", e.what());
        }
        running.store(false);
        audio.join();

        AnimaudioStats stats = engine.stats();
        std::printf("%llu frames rendered, peak %.3f, %llu commands applied\n",
                    static_cast<unsigned long long>(stats.frames), peak.load(),
                    static_cast<unsigned long long>(stats.commands_applied));
        return peak.load() > 0.0f ? 0 : 1;
    } catch (const animaudio::Error &e) {
        std::fprintf(stderr, "explosions: %s\n", e.what());
        return 1;
    }
}
