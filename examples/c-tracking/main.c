/*
 * The generated tracking filter (f32) in a plain C program: 10 s at rest with a constant
 * gyro bias, predicted every 40 ms, every gyro and accelerometer sample fused as a vector
 * update, the magnetometer every 160 ms, one GPS fix a second. The measurements are what
 * the spec's sensor models give for the true state — a second filter value holding it
 * (the initial state, at rest, with the gyro bias), read through the innovation of a row
 * fused on a copy with y = 0 — plus a small deterministic noise. Prints the estimated
 * gyro bias and exits 1 unless every row was fused and the bias was found within
 * 1e-3 rad/s.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "tracking.h"

/* The value row `row` would predict now: y - nu for y = 0, on a copy of the filter with
 * every gate open (parameters by name). */
static float predicted(const tracking_filter *f, tracking_row row)
{
    tracking_filter probe = *f;
    tracking_innovation innovation;
    const tracking_inputs none = {0};
    const char *name;
    uint32_t k;
    for (k = 0; (name = tracking_param_name(k)) != NULL; k++) {
        if (strncmp(name, "gate_", 5) == 0) {
            *tracking_param(&probe.params, name, NULL) = INFINITY;
        }
    }
    if (tracking_update_row(&probe, row, 0.0f, &none, &innovation) != TRACKING_ACCEPTED) {
        return 0.0f;
    }
    return -innovation.nu;
}

/* A small deterministic noise in [-amplitude, amplitude]. */
static float noise(uint32_t *state, float amplitude)
{
    *state ^= *state << 13;
    *state ^= *state >> 17;
    *state ^= *state << 5;
    return amplitude * ((float)(*state % 2001u) / 1000.0f - 1.0f);
}

/* Fuses measurement m (3 rows) at the true state's values plus noise. */
static int fuse(tracking_filter *f, const tracking_filter *truth, uint32_t m, float amplitude,
                uint32_t *rng)
{
    const tracking_span *span = tracking_measurement(m);
    const tracking_inputs none = {0};
    float y[3];
    tracking_reject result[3];
    uint32_t k;
    int fused = 0;
    for (k = 0; k < 3; k++) {
        y[k] = predicted(truth, (tracking_row)(span->offset + k)) + noise(rng, amplitude);
    }
    if (!tracking_update_measurement(f, m, y, 3, &none, result, NULL)) {
        return 0;
    }
    for (k = 0; k < 3; k++) {
        fused += result[k] == TRACKING_ACCEPTED;
    }
    return fused;
}

int main(void)
{
    static const float bias[3] = {0.02f, -0.01f, 0.005f};
    const tracking_inputs none = {0};
    tracking_filter f;
    tracking_filter truth;
    uint32_t rng = 12345u;
    int rows = 0;
    int fused = 0;
    int tick;
    uint32_t k;
    uint32_t n;
    const float *gate;

    tracking_init(&f);
    gate = tracking_param(&f.params, "gate_gyro", &n);
    printf("%s: %d states, %d rows, gate_gyro %g (%u value)\n", TRACKING_NAME,
           TRACKING_N_STATES, TRACKING_N_ROWS, (double)gate[0], (unsigned)n);
    truth = f;
    for (k = 0; k < 3; k++) {
        truth.x[TRACKING_IDX_W_0 + k] = 0.0f;
        truth.x[TRACKING_IDX_B_G_0 + k] = bias[k];
    }
    for (tick = 0; tick < 250; tick++) {
        tracking_predict(&f, 0.04f, &none);
        fused += fuse(&f, &truth, 0, 0.001f, &rng) + fuse(&f, &truth, 1, 0.01f, &rng);
        rows += 6;
        if (tick % 4 == 0) {
            fused += fuse(&f, &truth, 2, 0.003f, &rng);
            rows += 3;
        }
        if (tick % 25 == 0) {
            fused += fuse(&f, &truth, 3, 0.1f, &rng) + fuse(&f, &truth, 4, 0.01f, &rng);
            rows += 6;
        }
    }
    printf("rows fused: %d of %d\n", fused, rows);
    printf("gyro bias: %.5f %.5f %.5f rad/s (true %.5f %.5f %.5f)\n",
           (double)f.x[TRACKING_IDX_B_G_0], (double)f.x[TRACKING_IDX_B_G_1],
           (double)f.x[TRACKING_IDX_B_G_2], (double)bias[0], (double)bias[1], (double)bias[2]);
    for (k = 0; k < 3; k++) {
        if (!(fabsf(f.x[TRACKING_IDX_B_G_0 + k] - bias[k]) < 1e-3f)) {
            return 1;
        }
    }
    return fused == rows ? 0 : 1;
}
