// Vectors of N floats for the row kernels (GCC and Clang vector extensions), N the width of the
// machine's vector registers: 16 (one zmm) with AVX-512, 8 (one ymm) with AVX2, 4 (one xmm)
// otherwise. A block kernel keeps its sums in these across all its taps, so that a tap costs
// loads and arithmetic only, with no read-modify-write of the sums in memory.
//
// The width is a template parameter, and for_machine_width() runs a kernel compiled for the
// machine at its width: a vector wider than the registers is lowered into spills (16 floats on
// AVX2 made the separable filter 3.2x and the manifold 2.7x slower). Every function a kernel
// calls is always inlined into the entry point of its width, so that it is compiled for that
// target and no vector crosses a call (which -Wpsabi warns about).
#pragma once

#include <cstdint>
#include <cstring>
#include <type_traits>

#pragma GCC diagnostic ignored "-Wpsabi"
#if defined(__clang__)
#pragma clang diagnostic ignored "-Wpsabi"
#endif

#include "simd/dispatch.h"
#include "simd/fast_math.h"

namespace lf {

template <int N>
struct Lanes {
    // The attribute on a member typedef: GCC drops it from an alias template.
    typedef float F __attribute__((vector_size(4 * N)));
    typedef std::int32_t I __attribute__((vector_size(4 * N)));
    typedef std::uint32_t U __attribute__((vector_size(4 * N)));
};
template <int N>
using Vf = typename Lanes<N>::F;
template <class V>
constexpr int lanes_of = int(sizeof(V) / sizeof(float));
template <class V>
using IntsOf = typename Lanes<lanes_of<V>>::I;

template <int N>
LF_INLINE Vf<N> vload(const float* p) {
    Vf<N> v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
template <class V>
LF_INLINE void vstore(float* p, const V& v) {
    std::memcpy(p, &v, sizeof v);
}
/// The first n (< N) lanes, the rest 0; and the store of the first n lanes.
template <int N>
LF_INLINE Vf<N> vload_n(const float* p, int n) {
    float t[N] = {};
    std::memcpy(t, p, sizeof(float) * size_t(n));
    return vload<N>(t);
}
template <class V>
LF_INLINE void vstore_n(float* p, const V& v, int n) {
    float t[lanes_of<V>];
    vstore(t, v);
    std::memcpy(p, t, sizeof(float) * size_t(n));
}
/// Up to N lanes: all of them, or the first n.
template <int N>
LF_INLINE Vf<N> vload_upto(const float* p, int n) {
    return n == N ? vload<N>(p) : vload_n<N>(p, n);
}
template <class V>
LF_INLINE void vstore_upto(float* p, const V& v, int n) {
    if (n == lanes_of<V>) vstore(p, v);
    else vstore_n(p, v, n);
}
/// block(x, m) over [b, e) in blocks of m = N pixels, the last one of fewer (for vload_upto).
template <int N, class Block>
LF_INLINE void for_blocks(int b, int e, const Block& block) {
    int x = b;
    for (; x + N <= e; x += N) block(x, N);
    if (x < e) block(x, e - x);
}
template <class V>
LF_INLINE V vsplat(float f) {
    return V{} + f;
}
template <class V>
LF_INLINE V vabs(const V& v) {
    V x = v;
    IntsOf<V> i;
    std::memcpy(&i, &x, sizeof i);
    i &= 0x7fffffff;
    std::memcpy(&x, &i, sizeof x);
    return x;
}
/// The 16-lane exp paths below use inline assembly on zmm registers. GCC checks an asm's
/// operands where the function is compiled for AVX-512 (the kernels' 16-lane entry points);
/// Clang checks them in the template itself, where a 64-byte operand fits no register, so
/// Clang builds (the fuzzers) take the generic code, which gives the same results.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define LF_ZMM_ASM 1
#else
#define LF_ZMM_ASM 0
#endif
namespace detail {
/// fast_exp2_neg (fast_math.h), lane by lane, the same operations: the reference that the
/// 16-lane forms of vexp2_neg, vexp_neg and vexp2_neg_or_zero match to the bit.
template <class V>
LF_INLINE V vexp2_neg_ref(const V& v) {
    V t = v;
    t = t < vsplat<V>(kExp2Floor) ? vsplat<V>(kExp2Floor) : t;
    using I = IntsOf<V>;
    const I i = __builtin_convertvector(t, I);  // truncation, as int(t)
    const V f = t - __builtin_convertvector(i, V);
    const V p = exp2_fraction_poly(f);
    const I bits = (i + 127) << 23;
    V scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}
/// fast_exp_neg (fast_math.h), lane by lane.
template <class V>
LF_INLINE V vexp_neg_ref(const V& x) {
    return vexp2_neg_ref((x < vsplat<V>(kExpFloor) ? vsplat<V>(kExpFloor) : x) * kLog2e);
}
template <class V>
LF_INLINE V vexp2_neg_or_zero_ref(const V& t) {
    return t < vsplat<V>(kExp2Floor) ? vsplat<V>(0.0f) : vexp2_neg_ref(t);
}

#if LF_ZMM_ASM
/// The polynomial of fast_exp2_neg at f = t - trunc(t), in 16 lanes.
LF_INLINE Vf<16> exp2_poly16(const Vf<16>& t, Vf<16>& ti) {
    using V = Vf<16>;
    asm("vrndscaleps $11, %1, %0" : "=v"(ti) : "v"(t));  // trunc(t), as a float
    const V f = t - ti;
    const V p = exp2_fraction_poly(f);
    return p;
}
/// 2^t for t in [-125.9, 0]: vrndscaleps and vscalefps split off trunc(t) and put it back, 2
/// instructions where the conversions to and from integers, the exponent's bits and the
/// product take 5 (trunc(t) >= -125, so p 2^trunc(t) is normal and exact either way). Inline
/// assembly, because the intrinsics cannot be inlined into a kernel template that has no
/// target of its own (only its 16-lane entry point has one; see for_machine_width).
LF_INLINE Vf<16> exp2_16(const Vf<16>& t) {
    Vf<16> ti, r;
    const Vf<16> p = exp2_poly16(t, ti);
    asm("vscalefps %2, %1, %0" : "=v"(r) : "v"(p), "v"(ti));
    return r;
}
/// max(x, c) in 16 lanes, x > c ? x : c (a NaN gives c): one vmaxps, where GCC makes a
/// compare and a blend of the select.
LF_INLINE Vf<16> max16(const Vf<16>& x, float c) {
    Vf<16> r;
    asm("vmaxps %2, %1, %0" : "=v"(r) : "v"(x), "v"(vsplat<Vf<16>>(c)));
    return r;
}
#endif
}  // namespace detail

/// 2^t for t <= 0, clamped at 2^-125.9 (fast_exp2_neg, lane by lane). A NaN gives NaN, but
/// 2^-125.9 at 16 lanes (the max); the kernels pass none.
template <class V>
LF_INLINE V vexp2_neg(const V& t) {
#if LF_ZMM_ASM
    if constexpr (lanes_of<V> == 16) return detail::exp2_16(detail::max16(t, kExp2Floor));
#endif
    return detail::vexp2_neg_ref(t);
}
/// exp(x) for x <= 0, clamped at exp(-87) (fast_exp_neg, lane by lane). At 16 lanes one max
/// clamps x log2(e) at -87 log2(e) (the same as clamping x at -87 first: the product is
/// monotonic), and the clamp at 2^-125.9 is never reached. A NaN gives NaN, but exp(-87) at 16
/// lanes.
template <class V>
LF_INLINE V vexp_neg(const V& x) {
#if LF_ZMM_ASM
    if constexpr (lanes_of<V> == 16) return detail::exp2_16(detail::max16(x * kLog2e, kExpFloor * kLog2e));
#endif
    return detail::vexp_neg_ref(x);
}
/// t < -125.9 ? 0 : vexp2_neg(t) (a NaN gives NaN, but 0 at 16 lanes). At 16 lanes the
/// compare writes a mask register and the scalef zeroes the lanes outside it: 2 instructions
/// where the clamp, the compare and the blend take 3. The lanes outside may hold any value
/// (-inf, NaN), since none is kept.
template <class V>
LF_INLINE V vexp2_neg_or_zero(const V& t) {
#if LF_ZMM_ASM
    if constexpr (lanes_of<V> == 16) {
        Vf<16> ti, r;
        const Vf<16> p = detail::exp2_poly16(t, ti);
        unsigned short k;
        asm("vcmpps $29, %2, %1, %0" : "=Yk"(k) : "v"(t), "v"(vsplat<Vf<16>>(kExp2Floor)));  // t >= -125.9 (GE_OQ)
        asm("vscalefps %2, %1, %0%{%3%}%{z%}" : "=v"(r) : "v"(p), "v"(ti), "Yk"(k));
        return r;
    }
#endif
    return detail::vexp2_neg_or_zero_ref(t);
}

/// Lanes [lo, hi) of p[0, N), the others 0; only those lanes are read (p + lane may lie
/// outside the array for the others: the address is formed as an integer). At 16 lanes one
/// masked load, which faults on no lane outside the mask.
template <int N>
LF_INLINE Vf<N> vload_lanes(std::uintptr_t p, int lo, int hi) {
#if LF_ZMM_ASM
    if constexpr (N == 16) {
        const unsigned short k = (unsigned short)(((1u << hi) - 1u) & ~((1u << lo) - 1u));
        Vf<16> r;
        asm("vmovups (%1), %0%{%2%}%{z%}" : "=v"(r) : "r"(p), "Yk"(k), "m"(*reinterpret_cast<const float(*)[16]>(p)));
        return r;
    }
#endif
    float t[N] = {};
    for (int i = lo; i < hi; ++i) t[i] = reinterpret_cast<const float*>(p + sizeof(float) * size_t(i))[0];
    return vload<N>(t);
}

/// The fold of the lanes of v by op (min, max, or): log2 N butterfly steps, each a permute of
/// v with its lanes k ^ h (h = N/2 ... 1) and op of the two, leave the result in every lane.
template <class V, class Op>
LF_INLINE auto vfold(V v, const Op& op) {
    using I = IntsOf<V>;
    constexpr int N = lanes_of<V>;
    for (int h = N / 2; h >= 1; h /= 2) {
        I m;
        for (int k = 0; k < N; ++k) m[k] = k ^ h;
#if defined(__GNUC__) && !defined(__clang__)
        v = op(v, __builtin_shuffle(v, m));
#else
        V p;
        for (int k = 0; k < N; ++k) p[k] = v[m[k]];
        v = op(v, p);
#endif
    }
    return v[0];
}

/// Lane k of the result is lane idx[k] of the 2N values a then b (0 <= idx[k] < 2N): one
/// two-source permute (vpermt2ps at 16 lanes). Clang's vector extension has no such shuffle
/// with indices known only at run time; it picks lane by lane, the same values.
template <int N>
LF_INLINE Vf<N> vpick2(const Vf<N>& a, const Vf<N>& b, const typename Lanes<N>::I& idx) {
#if defined(__GNUC__) && !defined(__clang__)
    return __builtin_shuffle(a, b, idx);
#else
    float t[2 * N];
    std::memcpy(t, &a, sizeof a), std::memcpy(t + N, &b, sizeof b);
    Vf<N> r;
    for (int k = 0; k < N; ++k) r[k] = t[idx[k] & (2 * N - 1)];
    return r;
#endif
}

}  // namespace lf
