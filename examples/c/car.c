/*
 * A C game loop embedding animaudio through its C interface: a car accelerates
 * through its gears (rpm rising, dropping at each shift, load off while the clutch
 * is in and after the driver lifts), driven at 60 Hz for ten seconds, then faded
 * out; the audio is rendered in 256-frame blocks, as a device callback would pull
 * it, and written to a 32-bit float WAV.
 *
 *   cargo rustc --release --lib --no-default-features --features capi --crate-type staticlib,cdylib
 *   cc -std=c11 -O2 -ffp-contract=off -I examples/c examples/c/car.c \
 *      target/release/libanimaudio.a -lm -lpthread -ldl -o car
 *   ./car behaviors/car_engine.toml car.wav
 *
 * or from a bundle (what `animaudio export` writes for a platform), read into
 * memory by the game as it reads its own files, then opened from there:
 *
 *   animaudio export behaviors/car_engine.toml --platform ps2 -o build/ps2
 *   ./car --bundle build/ps2/animaudio.bundle car.wav
 *
 * examples/car_gears.rs sends the same commands through the Rust API (with
 * `--bundle`, to the same bundle's program) and checks this program's WAV against
 * its own render, bit for bit (.ci/run does both).
 * (-ffp-contract=off keeps the car's arithmetic from being fused into FMAs, so
 * that it computes what the Rust version computes.)
 */
#include "animaudio.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RATE 48000
#define GAME_HZ 60
#define SECONDS 10
#define LIFT_AT 8.5
#define BLOCK 256

/* Report a failed call with animaudio's message and leave. */
static void check(AnimaudioStatus status, const char *what) {
    if (status != ANIMAUDIO_OK) {
        fprintf(stderr, "car: %s: %s: %s\n", what, animaudio_status_name(status),
                animaudio_last_error());
        exit(1);
    }
}

/* Read a whole file into memory (a game would read its pack file); NULL on failure. */
static unsigned char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    unsigned char *bytes = NULL;
    size_t used = 0, capacity = 0, n;
    do {
        if (used == capacity) {
            capacity = capacity * 2 + 65536;
            unsigned char *grown = realloc(bytes, capacity);
            if (!grown) {
                free(bytes);
                fclose(f);
                return NULL;
            }
            bytes = grown;
        }
        n = fread(bytes + used, 1, capacity - used, f);
        used += n;
    } while (n > 0);
    int failed = ferror(f);
    fclose(f);
    if (failed) {
        free(bytes);
        return NULL;
    }
    *len = used;
    return bytes;
}

/* Open a bundle from memory, list what it holds, and load its car_engine. */
static AnimaudioProgram load_from_bundle(AnimaudioEngine *engine, const char *path) {
    size_t len;
    unsigned char *bytes = read_file(path, &len);
    if (!bytes) {
        fprintf(stderr, "car: cannot read %s\n", path);
        exit(1);
    }
    AnimaudioBundle bundle;
    check(animaudio_open_bundle_memory(engine, bytes, len, path, strlen(path), &bundle),
          "open the bundle");
    free(bytes); /* the engine keeps its own copy */
    size_t count;
    check(animaudio_bundle_behavior_count(engine, bundle, &count), "count behaviours");
    printf("%s holds %zu behaviour(s):", path, count);
    for (size_t i = 0; i < count; i++) {
        const char *name;
        size_t name_len;
        check(animaudio_bundle_behavior_name(engine, bundle, i, &name, &name_len), "name");
        printf(" %s", name);
    }
    printf("\n");
    AnimaudioProgram program;
    check(animaudio_load_bundle_behavior(engine, bundle, "car_engine", 10, 10, &program),
          "load car_engine from the bundle");
    /* The program keeps the clips it plays; the bundle itself is not needed. */
    check(animaudio_bundle_close(engine, bundle), "close the bundle");
    return program;
}

/* The car: a throttle, a gearbox and an engine speed. */
typedef struct {
    double speed; /* m/s */
    int gear;
    double shift_timer; /* s */
    int throttle;
} Car;

static const double RATIOS[5] = {440.0, 260.0, 180.0, 135.0, 110.0}; /* rpm per m/s */

static double car_rpm(const Car *c) {
    double rpm = c->speed * RATIOS[c->gear];
    return rpm < 850.0 ? 850.0 : (rpm > 7000.0 ? 7000.0 : rpm);
}

/* One game frame of dt seconds at time t. */
static void car_step(Car *c, double t, double dt) {
    c->throttle = t < LIFT_AT && c->shift_timer <= 0.0;
    if (c->shift_timer > 0.0) {
        c->shift_timer -= dt;
    }
    double accel = c->throttle ? 9.0 / (1.0 + 0.4 * (double)c->gear) : -1.5;
    double speed = c->speed + accel * dt;
    c->speed = speed < 0.0 ? 0.0 : speed;
    if (c->throttle && car_rpm(c) > 6200.0 && c->gear + 1 < 5) {
        c->gear += 1;          /* the rpm drops with the new ratio */
        c->shift_timer = 0.25; /* clutch in: load off */
    }
    if (!c->throttle && t >= LIFT_AT && car_rpm(c) < 2000.0 && c->gear > 0) {
        c->gear -= 1;
    }
}

/* The rendered audio, growing block by block. */
typedef struct {
    float *samples;
    size_t frames, capacity;
} Audio;

/* The "audio thread": here the same loop, pulling one block. */
static void render_block(AnimaudioRenderer *renderer, Audio *a) {
    if (a->frames + BLOCK > a->capacity) {
        a->capacity = a->capacity * 2 + BLOCK;
        a->samples = realloc(a->samples, 2 * a->capacity * sizeof(float));
        if (!a->samples) {
            fprintf(stderr, "car: out of memory\n");
            exit(1);
        }
    }
    check(animaudio_render(renderer, a->samples + 2 * a->frames, BLOCK), "render");
    a->frames += BLOCK;
}

static void put_u32(FILE *f, uint32_t v) {
    unsigned char b[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16),
                          (unsigned char)(v >> 24)};
    fwrite(b, 1, 4, f);
}

static void put_u16(FILE *f, uint16_t v) {
    unsigned char b[2] = {(unsigned char)v, (unsigned char)(v >> 8)};
    fwrite(b, 1, 2, f);
}

/* A stereo 32-bit float WAV (format 3), little-endian whatever the machine. */
static int write_wav(const char *path, const Audio *a) {
    FILE *f = fopen(path, "wb");
    if (!f) {
        return 0;
    }
    uint32_t data = (uint32_t)(a->frames * 2 * sizeof(float));
    fwrite("RIFF", 1, 4, f);
    put_u32(f, 36 + data);
    fwrite("WAVEfmt ", 1, 8, f);
    put_u32(f, 16);
    put_u16(f, 3); /* IEEE float */
    put_u16(f, 2);
    put_u32(f, RATE);
    put_u32(f, RATE * 8);
    put_u16(f, 8);
    put_u16(f, 32);
    fwrite("data", 1, 4, f);
    put_u32(f, data);
    for (size_t i = 0; i < 2 * a->frames; i++) {
        uint32_t bits;
        memcpy(&bits, &a->samples[i], sizeof bits);
        put_u32(f, bits);
    }
    return fclose(f) == 0;
}

int main(int argc, char **argv) {
    int from_bundle = argc == 4 && strcmp(argv[1], "--bundle") == 0;
    if (argc != 3 && !from_bundle) {
        fprintf(stderr, "usage: car BEHAVIOUR.toml OUT.wav\n       car --bundle BUNDLE OUT.wav\n");
        return 2;
    }
    const char *source = argv[argc - 2], *out_path = argv[argc - 1];
    if (animaudio_abi_version() != ANIMAUDIO_ABI_VERSION) {
        fprintf(stderr, "car: the library does not match animaudio.h\n");
        return 1;
    }

    /* Control thread: the engine, the car's program, its parameters, an instance. */
    AnimaudioSettings settings = animaudio_settings_default();
    settings.sample_rate = RATE;
    settings.max_instances = 16;
    settings.max_voices = 8;
    AnimaudioEngine *engine;
    AnimaudioRenderer *renderer;
    check(animaudio_engine_create(&settings, &engine, &renderer), "create the engine");

    AnimaudioProgram car_engine;
    if (from_bundle) {
        car_engine = load_from_bundle(engine, source);
    } else {
        check(animaudio_load_behavior_file(engine, source, strlen(source), 10, &car_engine),
              "load the car");
    }
    AnimaudioParam rpm, load;
    check(animaudio_param_id(engine, car_engine, "rpm", 3, &rpm), "rpm");
    check(animaudio_param_id(engine, car_engine, "load", 4, &load), "load");

    AnimaudioStartOptions options = animaudio_start_options_default();
    options.seed = 7;
    options.use_seed = 1;
    AnimaudioInstance car_sound;
    check(animaudio_start(engine, car_engine, &options, &car_sound), "start");

    Car car = {0.0, 0, 0.0, 1};
    Audio audio = {NULL, 0, 0};
    const double dt = 1.0 / GAME_HZ;
    for (int f = 0; f < SECONDS * GAME_HZ; f++) {
        double t = (double)f / GAME_HZ;
        car_step(&car, t, dt);
        check(animaudio_set_param(engine, car_sound, rpm, car_rpm(&car), dt), "set rpm");
        check(animaudio_set_param(engine, car_sound, load, car.throttle ? 1.0 : 0.0, 0.05),
              "set load");
        AnimaudioEvent events[8];
        size_t n;
        do {
            check(animaudio_poll_events(engine, events, 8, &n), "poll events");
        } while (n == 8);
        if (f % GAME_HZ == 0) {
            printf("%5.2f s  gear %d  %5.0f rpm  %s\n", t, car.gear + 1, car_rpm(&car),
                   car.throttle ? "on throttle" : "off");
        }
        /* Keep the audio up with game time. */
        size_t due = (size_t)(f + 1) * (RATE / GAME_HZ);
        while (audio.frames < due) {
            render_block(renderer, &audio);
        }
    }

    /* Fade the car out over half a second and render a second more. */
    check(animaudio_stop(engine, car_sound, ANIMAUDIO_STOP_FADE, 0.5), "stop");
    for (int b = 0; b < RATE / BLOCK; b++) {
        render_block(renderer, &audio);
    }
    AnimaudioEvent events[8];
    size_t n;
    check(animaudio_poll_events(engine, events, 8, &n), "poll events");
    for (size_t i = 0; i < n; i++) {
        if (events[i].kind == ANIMAUDIO_EVENT_FINISHED) {
            printf("the car's instance finished; its handle is now stale (is_alive %d)\n",
                   animaudio_is_alive(engine, events[i].instance));
        }
    }
    /* Mistakes are codes, never undefined behaviour: a stale handle, a null buffer. */
    AnimaudioStatus stale = animaudio_set_param(engine, car_sound, rpm, 3000.0, 0.0);
    AnimaudioStatus null = animaudio_render(renderer, NULL, BLOCK);
    printf("after it finished: %s (%s); a null buffer: %s\n", animaudio_status_name(stale),
           animaudio_last_error(), animaudio_status_name(null));
    if (stale != ANIMAUDIO_ERROR_STALE_HANDLE || null != ANIMAUDIO_ERROR_NULL_POINTER) {
        return 1;
    }
    AnimaudioStats stats;
    check(animaudio_stats(engine, &stats), "stats");

    animaudio_engine_destroy(engine);
    animaudio_renderer_destroy(renderer);
    if (!write_wav(out_path, &audio)) {
        fprintf(stderr, "car: cannot write %s\n", out_path);
        return 1;
    }
    printf("wrote %s (%.2f s); %llu commands applied, %llu refused\n", out_path,
           (double)audio.frames / RATE, (unsigned long long)stats.commands_applied,
           (unsigned long long)stats.commands_refused);
    free(audio.samples);
    return 0;
}
