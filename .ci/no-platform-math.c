/* Loaded with LD_PRELOAD under a test that flies the shipped scenarios: every transcendental
 * function of the platform's libm aborts, so a result path that still calls one (instead of
 * slung-math's pure-Rust versions) fails CI, whatever clippy.toml missed (a dependency's call,
 * say). Results that never touch the platform's libm are the same bits on every platform. */
#include <stdio.h>
#include <stdlib.h>

#define POISON(name, ...)                                                                     \
    double name(__VA_ARGS__) {                                                                \
        fprintf(stderr, "platform libm called on a result path: " #name "\n");               \
        abort();                                                                              \
    }

POISON(sin, double x)
POISON(cos, double x)
POISON(tan, double x)
POISON(asin, double x)
POISON(acos, double x)
POISON(atan, double x)
POISON(atan2, double y, double x)
POISON(sinh, double x)
POISON(cosh, double x)
POISON(tanh, double x)
POISON(exp, double x)
POISON(exp2, double x)
POISON(expm1, double x)
POISON(log, double x)
POISON(log2, double x)
POISON(log10, double x)
POISON(log1p, double x)
POISON(pow, double x, double y)
POISON(hypot, double x, double y)
POISON(cbrt, double x)

void sincos(double x, double *s, double *c) {
    (void)x, (void)s, (void)c;
    fprintf(stderr, "platform libm called on a result path: sincos\n");
    abort();
}
