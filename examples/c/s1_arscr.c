/* The paper's S1 loop with ARSCR, written as a real-time loop calls the C ABI: encoder counts
 * in, motor forces out, the plant being the simulator's step. Prints one line per sample with
 * the bits of u1 u2 x1 x2 (N, N, m, m) in hex: `examples/c/Makefile` compares them with the
 * Rust run (`cargo run -p gantry-ffi --example s1_reference`). The cost per controller step is
 * printed to stderr.
 *
 * Usage: s1_arscr [DURATION_S]   (default 20, the paper's S1 run) */
#define _POSIX_C_SOURCE 199309L
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "gantry.h"

static uint64_t bits(double v) {
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define CHECK(call)                                                                   \
    do {                                                                              \
        GantryStatus st_ = (call);                                                    \
        if (st_ != GANTRY_STATUS_OK) {                                                \
            fprintf(stderr, "s1_arscr: %s returned status %d\n", #call, (int)st_);    \
            return 1;                                                                 \
        }                                                                             \
    } while (0)

int main(int argc, char **argv) {
    const double ts_s = 5e-4, resolution_m = 1e-6, h_m = 0.1;
    double duration_s = 20.0;
    if (argc > 1) {
        char *end = NULL;
        duration_s = strtod(argv[1], &end);
        if (end == argv[1] || *end != '\0' || !(duration_s >= 0.0)) {
            fprintf(stderr, "s1_arscr: DURATION_S: expected seconds >= 0, got `%s`\n", argv[1]);
            return 2;
        }
    }
    const uint64_t n = (uint64_t)(duration_s / ts_s + 0.5);

    /* Configure (all allocation happens here). */
    GantryLifecycleParams lc;
    GantryArscrParams ap;
    CHECK(gantry_lifecycle_params_default(&lc));
    lc.bumpless_tau_s = 0.0; /* the simulator starts ARSCR without a fade */
    CHECK(gantry_arscr_params_default(&ap));
    GantryController *ctrl = NULL;
    GantryEncoder *enc = NULL;
    GantryPlant *plant = NULL;
    CHECK(gantry_controller_new_arscr(&ap, &lc, &ctrl));
    CHECK(gantry_encoder_new(resolution_m, ts_s, 500.0, &enc));
    CHECK(gantry_plant_new_paper(ts_s, 2, h_m, &plant));

    GantryMeasurement m;
    GantryReference r;
    int64_t counts[2];
    double u[2] = {0.0, 0.0}, x[2];
    double step_s = 0.0, worst_s = 0.0;
    for (uint64_t k = 0; k <= n; k++) {
        const double t = (double)k * ts_s;
        CHECK(gantry_plant_counts(plant, resolution_m, counts));
        CHECK(gantry_encoder_measure(enc, counts, ts_s, h_m, 0.0, &m));
        if (k == 0) CHECK(gantry_controller_activate(ctrl, &m, u));
        CHECK(gantry_reference_s1(t, &r));
        const double t0 = now_s();
        GantryStatus st = gantry_controller_step(ctrl, t, ts_s, &m, &r, u);
        const double dt = now_s() - t0;
        step_s += dt;
        if (dt > worst_s) worst_s = dt;
        if (st != GANTRY_STATUS_OK) {
            fprintf(stderr, "s1_arscr: step %" PRIu64 " status %d\n", k, (int)st);
            return 1;
        }
        CHECK(gantry_plant_motor_positions(plant, x));
        printf("%016" PRIx64 " %016" PRIx64 " %016" PRIx64 " %016" PRIx64 "\n", bits(u[0]),
               bits(u[1]), bits(x[0]), bits(x[1]));
        if (k < n) CHECK(gantry_plant_advance(plant, u));
    }
    fprintf(stderr, "s1_arscr: %" PRIu64 " steps, gantry_controller_step mean %.0f ns, worst %.0f ns\n",
            n + 1, 1e9 * step_s / (double)(n + 1), 1e9 * worst_s);
    gantry_controller_free(ctrl);
    gantry_encoder_free(enc);
    gantry_plant_free(plant);
    return 0;
}
