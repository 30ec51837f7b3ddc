// Central-difference gradient check of the RMDN in double precision: every parameter block (LSTM
// weights and biases of each layer, MDN head) and the inputs, with and without dropout.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "ductus/planner/rmdn.hpp"

using namespace ductus::rmdn;

namespace {

struct Problem {
    std::vector<double> x, y, mask;
    Batch<double> batch() const { return {5, 3, x, y, mask}; }
};

Problem make_problem(const Shape& s, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    Problem p;
    const int N = 5 * 3;
    for (int i = 0; i < s.inputs * N; ++i) p.x.push_back(n(rng));
    for (int i = 0; i < 2 * N; ++i) p.y.push_back(n(rng));
    p.mask.assign(N, 1.0);
    // Window 2 ends after three steps: its last two steps are padding.
    p.mask[3 * 3 + 2] = 0.0;
    p.mask[4 * 3 + 2] = 0.0;
    return p;
}

double norm_relative_error(const std::vector<double>& a, const std::vector<double>& b) {
    double d = 0, na = 0, nb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        d += (a[i] - b[i]) * (a[i] - b[i]);
        na += a[i] * a[i];
        nb += b[i] * b[i];
    }
    return std::sqrt(d) / std::max({std::sqrt(na), std::sqrt(nb), 1e-300});
}

void check_gradients(double keep) {
    const Shape shape{5, 6, 2, 3};
    Network<double> net(shape);
    net.initialise(11);
    // Non-trivial biases so every gate and mixture term is exercised.
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    for (double& p : net.params()) p += u(rng);
    Problem prob = make_problem(shape, 3);
    const std::uint64_t dseed = 99;
    std::vector<double> grad(net.params().size());
    std::vector<double> xgrad(prob.x.size());
    const double loss = net.loss(prob.batch(), grad, xgrad, keep, dseed);
    REQUIRE(std::isfinite(loss));
    const double h = 1e-5;
    for (const ParamBlock& b : net.blocks()) {
        std::vector<double> analytic, numeric;
        for (std::size_t i = 0; i < b.size(); ++i) {
            double& p = net.params()[b.offset + i];
            const double saved = p;
            p = saved + h;
            const double lp = net.loss(prob.batch(), {}, {}, keep, dseed);
            p = saved - h;
            const double lm = net.loss(prob.batch(), {}, {}, keep, dseed);
            p = saved;
            numeric.push_back((lp - lm) / (2 * h));
            analytic.push_back(grad[b.offset + i]);
        }
        const double err = norm_relative_error(analytic, numeric);
        INFO("block " << b.name << " keep " << keep << " relative error " << err);
        CHECK(err <= 1e-5);
        double mag = 0;
        for (double a : analytic) mag = std::max(mag, std::abs(a));
        CHECK(mag > 1e-6);  // the check is not vacuous
    }
    std::vector<double> numeric;
    for (std::size_t i = 0; i < prob.x.size(); ++i) {
        const double saved = prob.x[i];
        prob.x[i] = saved + h;
        const double lp = net.loss(prob.batch(), {}, {}, keep, dseed);
        prob.x[i] = saved - h;
        const double lm = net.loss(prob.batch(), {}, {}, keep, dseed);
        prob.x[i] = saved;
        numeric.push_back((lp - lm) / (2 * h));
    }
    const double err = norm_relative_error(xgrad, numeric);
    INFO("inputs keep " << keep << " relative error " << err);
    CHECK(err <= 1e-5);
    // Padding does not influence the loss: its input gradient is exactly zero.
    for (int i = 0; i < shape.inputs; ++i) CHECK(xgrad[(4 * 3 + 2) * shape.inputs + i] == 0.0);
}

// Central differences of mixture_nll with respect to the head outputs y.
std::vector<double> numeric_mixture_gradient(std::vector<double> y, int K, double x1, double x2) {
    std::vector<double> num(y.size());
    for (std::size_t i = 0; i < y.size(); ++i) {
        const double s = y[i];
        y[i] = s + 1e-6;
        const double lp = mixture_nll<double>(y.data(), K, x1, x2, nullptr);
        y[i] = s - 1e-6;
        const double lm = mixture_nll<double>(y.data(), K, x1, x2, nullptr);
        y[i] = s;
        num[i] = (lp - lm) / 2e-6;
    }
    return num;
}

}  // namespace

TEST_CASE("RMDN gradients match central differences in double precision", "[rmdn][gradient]") {
    SECTION("no dropout") { check_gradients(1.0); }
    SECTION("dropout with a fixed mask") { check_gradients(0.8); }
}

TEST_CASE("mixture NLL gradient matches central differences, including extreme correlations", "[rmdn][gradient]") {
    const int K = 4;
    std::mt19937_64 rng(8);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<double> y(6 * K);
        for (double& v : y) v = n(rng);
        if (trial % 4 == 0) y[4 * K] = 6.0;  // ρ close to 1
        const double x1 = n(rng), x2 = n(rng);
        std::vector<double> g(6 * K);
        const double L = mixture_nll(y.data(), K, x1, x2, g.data());
        REQUIRE(std::isfinite(L));
        const std::vector<double> num = numeric_mixture_gradient(y, K, x1, x2);
        CHECK(norm_relative_error(g, num) <= 1e-5);
    }
    // x1 unknown (NaN): the marginal over x2, with zero gradient for every x1 and ρ term.
    for (int trial = 0; trial < 10; ++trial) {
        std::vector<double> y(6 * K);
        for (double& v : y) v = n(rng);
        const double x1 = std::nan(""), x2 = n(rng);
        std::vector<double> g(6 * K);
        const double L = mixture_nll(y.data(), K, x1, x2, g.data());
        REQUIRE(std::isfinite(L));
        const std::vector<double> num = numeric_mixture_gradient(y, K, x1, x2);
        CHECK(norm_relative_error(g, num) <= 1e-5);
        for (int k = 0; k < K; ++k) CHECK((g[k] == 0.0 && g[2 * K + k] == 0.0 && g[4 * K + k] == 0.0));
    }
    std::vector<double> y0{0, 0, 0, 0, 0, 0};
    CHECK(mixture_nll<double>(y0.data(), 1, std::nan(""), 2.0, nullptr) == Approx(0.5 * std::log(2 * M_PI) + 2.0).epsilon(1e-12));
    // A single standard normal component: L = log 2π + (x1² + x2²)/2.
    std::vector<double> y1{0, 0, 0, 0, 0, 0};
    CHECK(mixture_nll<double>(y1.data(), 1, 1.0, 2.0, nullptr) == Approx(std::log(2 * M_PI) + 2.5).epsilon(1e-12));
}
