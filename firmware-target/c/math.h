/*
 * The part of <math.h> the generated C filter uses, for a bare-metal toolchain that ships
 * no C library (Debian's gcc-arm-none-eabi without newlib): the firmware's build script
 * compiles the filter with -ffreestanding (no hosted headers) and this directory first
 * on the include path. With -fno-math-errno the square roots are the FPU's vsqrt.f32
 * (and a call for the f64 one, which the f32 filter never makes).
 */
#ifndef FIRMWARE_MATH_H
#define FIRMWARE_MATH_H

#define INFINITY (__builtin_inff())
#define NAN (__builtin_nanf(""))
#define isfinite(x) __builtin_isfinite(x)
#define sqrtf(x) __builtin_sqrtf(x)
#define sqrt(x) __builtin_sqrt(x)

#endif /* FIRMWARE_MATH_H */
