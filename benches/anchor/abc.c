/* The ABC advection workload of benches/abc.rs in C, vectorised by gcc with glibc's libmvec
 * (the vector sin/cos that <math.h> declares under -ffast-math): the speed anchor.
 *
 * Build and run (see benches/anchor/README.md):
 *   gcc -O3 -march=native -ffast-math -o /tmp/abc-anchor benches/anchor/abc.c -lm
 *   /tmp/abc-anchor N STEPS
 * Last line: "particle-steps/s X checksum C", as the Rust example abc-advection prints.
 *
 * Same arithmetic as examples/abc-advection/field.rs: four modes k = 1, 2, 4, 8 with
 * amplitude 1/k and phase omega t, omega = 0.5 (m + 1); RK4 with dt = 0.01; initial positions
 * 2 pi frac(i g_c) on an additive-recurrence (R3) sequence. (-ffast-math lets gcc reorder and
 * fuse, so the checksum agrees with Rust's to about 1e-12 relative, not bit for bit.) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define MODES 4
static const double AMP_A = 1.0, AMP_B = 0.816496580927726, AMP_C = 0.5773502691896257;

static inline void velocity(double t, double x, double y, double z, double *u, double *v,
                            double *w) {
    double su = 0.0, sv = 0.0, sw = 0.0;
    for (int m = 0; m < MODES; m++) {
        double k = (double)(1 << m), a = 1.0 / k, ph = 0.5 * (m + 1) * t;
        double sx = sin(k * x + ph), cx = cos(k * x + ph);
        double sy = sin(k * y + ph), cy = cos(k * y + ph);
        double sz = sin(k * z + ph), cz = cos(k * z + ph);
        su += a * (AMP_A * sz + AMP_C * cy);
        sv += a * (AMP_B * sx + AMP_A * cz);
        sw += a * (AMP_C * sy + AMP_B * cx);
    }
    *u = su;
    *v = sv;
    *w = sw;
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 100000;
    long steps = argc > 2 ? atol(argv[2]) : 100;
    if (n <= 0 || steps <= 0) {
        fprintf(stderr, "usage: abc-anchor N STEPS (both positive)\n");
        return 2;
    }
    double *X = malloc(n * sizeof(double)), *Y = malloc(n * sizeof(double)),
           *Z = malloc(n * sizeof(double));
    const double G[3] = {0.8191725133961645, 0.6710436067037893, 0.5497004779019703};
    const double TAU = 6.283185307179586;
    for (long i = 0; i < n; i++) {
        double p[3];
        for (int c = 0; c < 3; c++) {
            double q = (double)i * G[c];
            p[c] = TAU * (q - floor(q));
        }
        X[i] = p[0];
        Y[i] = p[1];
        Z[i] = p[2];
    }
    const double dt = 0.01;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long s = 0; s < steps; s++) {
        double t = (double)s * dt;
#pragma omp simd
        for (long i = 0; i < n; i++) {
            double x = X[i], y = Y[i], z = Z[i];
            double k1u, k1v, k1w, k2u, k2v, k2w, k3u, k3v, k3w, k4u, k4v, k4w;
            velocity(t, x, y, z, &k1u, &k1v, &k1w);
            velocity(t + 0.5 * dt, x + 0.5 * dt * k1u, y + 0.5 * dt * k1v, z + 0.5 * dt * k1w,
                     &k2u, &k2v, &k2w);
            velocity(t + 0.5 * dt, x + 0.5 * dt * k2u, y + 0.5 * dt * k2v, z + 0.5 * dt * k2w,
                     &k3u, &k3v, &k3w);
            velocity(t + dt, x + dt * k3u, y + dt * k3v, z + dt * k3w, &k4u, &k4v, &k4w);
            X[i] = x + dt / 6.0 * k1u + dt / 3.0 * k2u + dt / 3.0 * k3u + dt / 6.0 * k4u;
            Y[i] = y + dt / 6.0 * k1v + dt / 3.0 * k2v + dt / 3.0 * k3v + dt / 6.0 * k4v;
            Z[i] = z + dt / 6.0 * k1w + dt / 3.0 * k2w + dt / 3.0 * k3w + dt / 6.0 * k4w;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double secs = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
    double sum = 0.0;
    for (long i = 0; i < n; i++) sum += X[i] + Y[i] + Z[i];
    printf("particle-steps/s %.6e checksum %.16e\n", (double)n * steps / secs, sum);
    free(X);
    free(Y);
    free(Z);
    return 0;
}
