#include "sigma_kernel.hpp"

#include <array>
#include <cmath>

// GCC needs ivdep to vectorise the sample loops; clang has no such pragma and relies on the
// restrict-qualified pointers alone.
#if defined(__clang__)
#define DUCTUS_IVDEP
#else
#define DUCTUS_IVDEP _Pragma("GCC ivdep")
#endif

namespace ductus::detail {
namespace {

constexpr double kInvSqrt2Pi = 0.398942280401432677939946059934;
using Coefficients = std::array<double, kMillsTerms>;

// Lognormal CDF w and speed Λ at τ = t − t0. Φ's upper tail is the Chebyshev series of the Mills
// ratio (Clenshaw, fully unrolled so the loop over samples vectorises) times φ(a).
inline void lognormal(const StrokeKernel& k, const Coefficients& c, double tau, double& w, double& speed) {
    const double z = (std::log(tau) - k.mu) * k.inv_sigma;
    const double gauss = std::exp(-0.5 * z * z);
    double a = std::fabs(z);
    a = a < kMillsRange ? a : kMillsRange;
    const double y = a * (2.0 / kMillsRange) - 1.0;
    const double y2 = 2.0 * y;
    double b1 = 0.0;
    double b2 = 0.0;
#pragma GCC unroll 64
    for (std::size_t j = kMillsTerms - 1; j >= 1; --j) {
        const double b0 = c[j] + y2 * b1 - b2;
        b2 = b1;
        b1 = b0;
    }
    const double tail = (c[0] + y * b1 - b2) * gauss * kInvSqrt2Pi;
    w = z >= 0.0 ? 1.0 - tail : tail;
    speed = gauss * k.lambda_scale / tau;
}

// sin and cos of x for |x| < π, branch-free (libm's sincos has no vector form): Taylor series at
// x/2 (|x/2| < π/2, truncation below 4e-15), then the double-angle formulas.
inline void sin_cos(double x, double& s, double& c) {
    const double h = 0.5 * x;
    const double h2 = h * h;
    double ps = 1.0 / 121645100408832000.0;  // 1/19!
    double pc = 1.0 / 2432902008176640000.0;  // 1/20!
    // Horner over odd (sine) and even (cosine) factorials, highest first.
    constexpr double inv_fact[] = {1.0, 1.0, 1.0 / 2, 1.0 / 6, 1.0 / 24, 1.0 / 120, 1.0 / 720, 1.0 / 5040,
                                   1.0 / 40320, 1.0 / 362880, 1.0 / 3628800, 1.0 / 39916800, 1.0 / 479001600,
                                   1.0 / 6227020800, 1.0 / 87178291200, 1.0 / 1307674368000,
                                   1.0 / 20922789888000, 1.0 / 355687428096000, 1.0 / 6402373705728000};
#pragma GCC unroll 16
    for (int k = 17; k >= 1; k -= 2) ps = inv_fact[k] - h2 * ps;  // sin h / h
#pragma GCC unroll 16
    for (int k = 18; k >= 0; k -= 2) pc = inv_fact[k] - h2 * pc;  // cos h
    const double sh = h * ps;
    s = 2.0 * sh * pc;
    c = pc * pc - sh * sh;
}

void accumulate_straight(const StrokeKernel& kernel, const Coefficients& c, const double* __restrict times, std::size_t n, double* __restrict px,
                         double* __restrict py, double* __restrict vx, double* __restrict vy) {
    const StrokeKernel k = kernel;  // a local copy cannot alias the outputs
DUCTUS_IVDEP
    for (std::size_t j = 0; j < n; ++j) {
        double w;
        double speed;
        lognormal(k, c, times[j] - k.t0, w, speed);
        px[j] += w * k.dx;
        py[j] += w * k.dy;
        vx[j] += speed * k.dx;
        vy[j] += speed * k.dy;
    }
}

void accumulate_arc(const StrokeKernel& kernel, const Coefficients& c, const double* __restrict times, std::size_t n, double* __restrict px,
                    double* __restrict py, double* __restrict vx, double* __restrict vy) {
    const StrokeKernel k = kernel;  // a local copy cannot alias the outputs
    const double s_vel = k.h;
DUCTUS_IVDEP
    for (std::size_t j = 0; j < n; ++j) {
        double w;
        double speed;
        lognormal(k, c, times[j] - k.t0, w, speed);
        // β = θw, α = θ(1 − w) = θ − β; displacement (sin β / sin θ)·R(α)Δ, velocity Λh·R(α − β)Δ.
        const double beta = k.theta * w;
        double sb;
        double cb;
        sin_cos(beta, sb, cb);
        const double sa = k.sin_theta * cb - k.cos_theta * sb;
        const double ca = k.cos_theta * cb + k.sin_theta * sb;
        const double r = sb * k.inv_sin_theta;
        px[j] += r * (ca * k.dx - sa * k.dy);
        py[j] += r * (sa * k.dx + ca * k.dy);
        const double cp = ca * cb + sa * sb;  // cos(α − β)
        const double sp = sa * cb - ca * sb;  // sin(α − β)
        const double s = speed * s_vel;
        vx[j] += s * (cp * k.dx - sp * k.dy);
        vy[j] += s * (sp * k.dx + cp * k.dy);
    }
}

}  // namespace

void accumulate_stroke(const StrokeKernel& k, const double* times, std::size_t n, double* px, double* py, double* vx,
                       double* vy) {
    Coefficients c;
    const double* src = mills_coefficients();
    for (std::size_t j = 0; j < kMillsTerms; ++j) c[j] = src[j];
    if (k.theta == 0.0)
        accumulate_straight(k, c, times, n, px, py, vx, vy);
    else
        accumulate_arc(k, c, times, n, px, py, vx, vy);
}

}  // namespace ductus::detail
