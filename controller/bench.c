/* Step the crossing controller over 1e6 control instants of a plan file and time each step.
 *
 *     ./bench PLAN [INSTANTS]      (make run-bench: the paper's Case 2 at the default conditions)
 *
 * The measurements are the table's own joint angles and platform angle, quantised to 16-bit encoder
 * counts (C, when the plan has the sensor on C, to 10 um steps) and offset by a few counts that change
 * from pass to pass, so that the law has an error to correct and the crossing-condition blends run
 * where the plan crosses. The plan (a few thousand
 * instants) is passed through as many times as it takes, re-initialised between passes (not timed).
 * Each step is timed with clock_gettime(CLOCK_MONOTONIC); the last line is
 * "median_us=... p999_us=..." (the median and the 99.9th percentile of the step's time, us). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "controller.h"

#define MAX_ROWS 2000000
static double table[MAX_ROWS * CROSSING_ROW];
static double times[1000000];

static int compare(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

int main(int argc, char **argv) {
    crossing_params p;
    crossing_controller c;
    size_t rows, n, i = 0, passes = 0, failed = 0;
    int line, status;
    const double count = 2.0 * 3.141592653589793 / 65536.0;
    const double point = 1e-5; /* conditions.POINT_RESOLUTION, m (read when the plan has the sensor on C) */
    double tau[3], sum = 0.0, checksum = 0.0;
    if (argc < 2) {
        fprintf(stderr, "usage: %s PLAN [INSTANTS]\n", argv[0]);
        return 2;
    }
    n = argc > 2 ? (size_t)strtod(argv[2], NULL) : 1000000;
    if (n < 1 || n > sizeof times / sizeof times[0]) {
        fprintf(stderr, "%s: INSTANTS must be in 1..1000000\n", argv[0]);
        return 2;
    }
    status = crossing_load(argv[1], &p, table, MAX_ROWS, &rows, &line);
    if (status != 0) {
        fprintf(stderr, "%s: cannot read the plan file %s (status %d at line %d)\n", argv[0], argv[1], status, line);
        return 2;
    }
    while (i < n) {
        const double offset = (double)((int)(passes % 7) - 3); /* counts */
        if (crossing_init(&c, &p, table, rows) != 0) {
            fprintf(stderr, "%s: the plan file %s is refused by crossing_init\n", argv[0], argv[1]);
            return 2;
        }
        for (size_t k = 0; k < rows && i < n; k++, i++) {
            const double *r = table + k * c.row; /* CROSSING_ROW, CROSSING_LQR_ROW for an LQR plan */
            double q[3], phi, C[2], t0, t1;
            for (int j = 0; j < 3; j++) q[j] = (nearbyint(r[10 + j] / count) + offset) * count;
            phi = (nearbyint(r[3] / count) - offset) * count;
            for (int j = 0; j < 2; j++) C[j] = (nearbyint(r[1 + j] / point) + offset) * point;
            t0 = now_us();
            status = crossing_step(&c, q, phi, C, 1, tau);
            t1 = now_us();
            times[i] = t1 - t0;
            failed += status < 0;
            checksum += tau[0] + tau[1] + tau[2];
        }
        passes++;
    }
    for (i = 0; i < n; i++) sum += times[i];
    qsort(times, n, sizeof times[0], compare);
    printf("plan=%s rows=%zu instants=%zu passes=%zu kind=%d failed_steps=%zu checksum=%.6g\n", argv[1], rows, n,
           passes, p.kind, failed, checksum);
    printf("mean_us=%.4f p99_us=%.4f max_us=%.4f\n", sum / n, times[(size_t)(0.99 * (n - 1))], times[n - 1]);
    printf("median_us=%.4f p999_us=%.4f\n", times[(n - 1) / 2], times[(size_t)(0.999 * (n - 1))]);
    return 0;
}
