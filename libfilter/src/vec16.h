// 16 floats as one value, for the row kernels (GCC vector extensions): one zmm register on
// AVX-512, two ymm on AVX2, four xmm otherwise. A block kernel keeps its sums in these across
// all its taps, so that a tap costs loads and arithmetic only, with no read-modify-write of
// the sums in memory. The helpers are always inlined into the kernels' clones (image.h,
// LF_ROW_KERNEL), so no vector crosses a call (which -Wpsabi warns about).
#pragma once

#include <cstdint>
#include <cstring>

#pragma GCC diagnostic ignored "-Wpsabi"

namespace lf {

constexpr int kBlock = 16;
using Vf = float __attribute__((vector_size(4 * kBlock)));
using Vi = std::int32_t __attribute__((vector_size(4 * kBlock)));

__attribute__((always_inline)) inline Vf vload(const float* p) {
    Vf v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
__attribute__((always_inline)) inline void vstore(float* p, const Vf& v) { std::memcpy(p, &v, sizeof v); }
/// The first n (< kBlock) lanes, the rest 0; and the store of the first n lanes.
__attribute__((always_inline)) inline Vf vload_n(const float* p, int n) {
    float t[kBlock] = {};
    std::memcpy(t, p, sizeof(float) * size_t(n));
    return vload(t);
}
__attribute__((always_inline)) inline void vstore_n(float* p, const Vf& v, int n) {
    float t[kBlock];
    vstore(t, v);
    std::memcpy(p, t, sizeof(float) * size_t(n));
}
/// Up to kBlock lanes: all of them, or the first n.
__attribute__((always_inline)) inline Vf vload_upto(const float* p, int n) { return n == kBlock ? vload(p) : vload_n(p, n); }
__attribute__((always_inline)) inline void vstore_upto(float* p, const Vf& v, int n) {
    if (n == kBlock) vstore(p, v);
    else vstore_n(p, v, n);
}
__attribute__((always_inline)) inline Vf vsplat(float f) { return Vf{} + f; }
__attribute__((always_inline)) inline Vf vabs(const Vf& v) {
    Vf x = v;
    Vi i;
    std::memcpy(&i, &x, sizeof i);
    i &= 0x7fffffff;
    std::memcpy(&x, &i, sizeof x);
    return x;
}
/// fast_exp2_neg (guides.h), lane by lane, the same operations.
__attribute__((always_inline)) inline Vf vexp2_neg(const Vf& v) {
    Vf t = v;
    t = t < vsplat(-125.9f) ? vsplat(-125.9f) : t;
    const Vi i = __builtin_convertvector(t, Vi);  // truncation, as int(t)
    const Vf f = t - __builtin_convertvector(i, Vf);
    Vf p = vsplat(6.76744349e-3f);
    p = p * f + 5.30748167e-2f;
    p = p * f + 2.39341571e-1f;
    p = p * f + 6.93030310e-1f;
    p = p * f + 9.99997411e-1f;
    const Vi bits = (i + 127) << 23;
    Vf scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}
/// fast_exp_neg (guides.h), lane by lane.
__attribute__((always_inline)) inline Vf vexp_neg(const Vf& x) {
    return vexp2_neg((x < vsplat(-87.0f) ? vsplat(-87.0f) : x) * 1.44269504f);
}

}  // namespace lf
