// LSTM + MDN forward and backward passes with batched GEMMs over the four gates (DESIGN §5).
// Layout: every matrix is column-major with column t·B + b, so one time step is a contiguous block
// of B columns; input projections for all steps are one GEMM, and so are the weight gradients.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <type_traits>

// GCC 12 reports a false -Wmaybe-uninitialized inside its own AVX-512 intrinsics when Eigen
// instantiates float kernels; the warning is about the compiler header, not this code.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>

#include "ductus/planner/rmdn.hpp"
#include "rmdn_random.hpp"

namespace ductus::rmdn {
namespace {

constexpr int kMaxMixtures = 128;
constexpr int kMaxHidden = 1 << 16;
constexpr int kMaxLayers = 64;

template <class S>
using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <class S>
using MapM = Eigen::Map<Mat<S>>;
template <class S>
using MapCM = Eigen::Map<const Mat<S>>;
template <class S>
using MapV = Eigen::Map<Vec<S>>;
template <class S>
using MapCV = Eigen::Map<const Vec<S>>;

// σ(x) through tanh: vectorised by Eigen and free of overflow for large |x|.
template <class Derived>
void sigmoid_in_place(Eigen::ArrayBase<Derived>&& a) {
    using S = typename Derived::Scalar;
    a = (a * S(0.5)).tanh() * S(0.5) + S(0.5);
}

// Batch-1 products (sampling) read the weights from a packed copy: rows in tiles of 128 (then 16,
// zero-padded), each tile stored column after column, so one step streams the weights sequentially
// with eight AVX-512 accumulators held in registers. Each y[r] sums over the columns in order.
struct PackedMatrix {
    Eigen::Index rows = 0, cols = 0;
    std::vector<float, AlignedAllocator<float>> data;
};

template <int Tile>
const float* gemv_tile(const float* w, Eigen::Index cols, const float* x, const float* b, float* y, Eigen::Index valid) {
    float acc[Tile];
    for (int r = 0; r < Tile; ++r) acc[r] = r < valid ? b[r] : 0.0f;
    for (Eigen::Index j = 0; j < cols; ++j) {
        const float xj = x[j];
        for (int r = 0; r < Tile; ++r) acc[r] += w[r] * xj;
        w += Tile;
    }
    for (int r = 0; r < Tile && r < valid; ++r) y[r] = acc[r];
    return w;
}

void pack(PackedMatrix& p, const float* W, Eigen::Index rows, Eigen::Index cols) {
    p.rows = rows;
    p.cols = cols;
    p.data.clear();
    Eigen::Index r0 = 0;
    auto add_tile = [&](Eigen::Index tile) {
        for (Eigen::Index j = 0; j < cols; ++j)
            for (Eigen::Index r = 0; r < tile; ++r) p.data.push_back(r0 + r < rows ? W[j * rows + r0 + r] : 0.0f);
        r0 += tile;
    };
    while (r0 + 128 <= rows) add_tile(128);
    while (r0 < rows) add_tile(16);
}

void gemv_packed(const PackedMatrix& p, const float* x, const float* b, float* y) {
    const float* w = p.data.data();
    Eigen::Index r = 0;
    for (; r + 128 <= p.rows; r += 128) w = gemv_tile<128>(w, p.cols, x, b + r, y + r, 128);
    for (; r < p.rows; r += 16) w = gemv_tile<16>(w, p.cols, x, b + r, y + r, p.rows - r);
}

void check_shape(const Shape& s) {
    if (s.inputs < 1 || s.hidden < 1 || s.layers < 1 || s.mixtures < 1)
        throw std::invalid_argument("rmdn shape: inputs, hidden, layers and mixtures must be ≥ 1");
    if (s.mixtures > kMaxMixtures)
        throw std::invalid_argument("rmdn shape: at most " + std::to_string(kMaxMixtures) + " mixtures");
    // Keeps 4·hidden and inputs + hidden (int) from overflowing and the layer list finite.
    if (s.hidden > kMaxHidden || s.inputs > kMaxHidden || s.layers > kMaxLayers)
        throw std::invalid_argument("rmdn shape: at most " + std::to_string(kMaxHidden) + " inputs and hidden units and " +
                                    std::to_string(kMaxLayers) + " layers");
}

}  // namespace

std::vector<ParamBlock> parameter_layout(const Shape& shape) {
    check_shape(shape);
    std::vector<ParamBlock> blocks;
    std::size_t offset = 0;
    auto add = [&](std::string name, int rows, int cols) {
        blocks.push_back({std::move(name), offset, static_cast<std::size_t>(rows), static_cast<std::size_t>(cols)});
        offset += blocks.back().size();
    };
    const int H = shape.hidden;
    for (int l = 0; l < shape.layers; ++l) {
        const int in = l == 0 ? shape.inputs : H;
        add("lstm" + std::to_string(l) + ".W", 4 * H, in + H);
        add("lstm" + std::to_string(l) + ".b", 4 * H, 1);
    }
    add("head.W", shape.outputs(), H);
    add("head.b", shape.outputs(), 1);
    return blocks;
}

std::size_t parameter_count(const Shape& shape) {
    const auto blocks = parameter_layout(shape);
    return blocks.back().offset + blocks.back().size();
}

template <class S>
S mixture_nll(const S* y, int K, S x1, S x2, S* grad) {
    const S* mu1 = y;
    const S* mu2 = y + K;
    const S* s1 = y + 2 * K;
    const S* s2 = y + 3 * K;
    const S* rh = y + 4 * K;
    const S* ph = y + 5 * K;
    const S log2pi = static_cast<S>(std::log(2.0 * std::numbers::pi));
    const S ln2 = static_cast<S>(std::numbers::ln2);
    S pmax = ph[0];
    for (int k = 1; k < K; ++k) pmax = std::max(pmax, ph[k]);
    S psum = 0;
    for (int k = 0; k < K; ++k) psum += std::exp(ph[k] - pmax);
    const S lse_pi = pmax + std::log(psum);

    std::array<S, kMaxMixtures> a{};
    // log(1 − ρ²) = −2 log cosh ρ̂, computed without cancellation for large |ρ̂|.
    auto log_one_minus_rho2 = [&](S r) {
        const S ar = std::abs(r);
        return S(-2) * (ar + std::log1p(std::exp(S(-2) * ar)) - ln2);
    };
    // x1 = NaN: x1 is unknown (the Δt of a gesture's first stroke, which the ΣΛ model never uses);
    // the loss is then the marginal over x2, a univariate mixture of N(μ2, σ2).
    const bool marginal = std::isnan(x1);
    const S half_log2pi = S(0.5) * log2pi;
    for (int k = 0; k < K; ++k) {
        const S n2 = (x2 - mu2[k]) * std::exp(-s2[k]);
        if (marginal) {
            a[k] = (ph[k] - lse_pi) + (-half_log2pi - s2[k] - S(0.5) * n2 * n2);
            continue;
        }
        const S n1 = (x1 - mu1[k]) * std::exp(-s1[k]);
        const S rho = std::tanh(rh[k]);
        const S lom = log_one_minus_rho2(rh[k]);
        const S C = std::exp(-lom);
        const S Z = n1 * n1 + n2 * n2 - S(2) * rho * n1 * n2;
        a[k] = (ph[k] - lse_pi) + (-log2pi - s1[k] - s2[k] - S(0.5) * lom - S(0.5) * Z * C);
    }
    S amax = a[0];
    for (int k = 1; k < K; ++k) amax = std::max(amax, a[k]);
    S asum = 0;
    for (int k = 0; k < K; ++k) asum += std::exp(a[k] - amax);
    const S L = -(amax + std::log(asum));
    if (grad != nullptr && marginal) {
        for (int k = 0; k < K; ++k) {
            const S sig2 = std::exp(s2[k]);
            const S n2 = (x2 - mu2[k]) / sig2;
            const S gamma = std::exp(a[k] + L);
            grad[k] = grad[2 * K + k] = grad[4 * K + k] = S(0);
            grad[K + k] = -gamma * n2 / sig2;
            grad[3 * K + k] = -gamma * (n2 * n2 - S(1));
            grad[5 * K + k] = std::exp(ph[k] - lse_pi) - gamma;
        }
    } else if (grad != nullptr) {
        for (int k = 0; k < K; ++k) {
            const S sig1 = std::exp(s1[k]);
            const S sig2 = std::exp(s2[k]);
            const S n1 = (x1 - mu1[k]) / sig1;
            const S n2 = (x2 - mu2[k]) / sig2;
            const S rho = std::tanh(rh[k]);
            const S C = std::exp(-log_one_minus_rho2(rh[k]));
            const S Z = n1 * n1 + n2 * n2 - S(2) * rho * n1 * n2;
            const S gamma = std::exp(a[k] + L);
            const S pi = std::exp(ph[k] - lse_pi);
            grad[k] = -gamma * C / sig1 * (n1 - rho * n2);
            grad[K + k] = -gamma * C / sig2 * (n2 - rho * n1);
            grad[2 * K + k] = -gamma * (C * n1 * (n1 - rho * n2) - S(1));
            grad[3 * K + k] = -gamma * (C * n2 * (n2 - rho * n1) - S(1));
            grad[4 * K + k] = -gamma * (n1 * n2 + rho * (S(1) - C * Z));
            grad[5 * K + k] = pi - gamma;
        }
    }
    return L;
}

template <class S>
S bernoulli_nll(S e, S x3, S* grad) {
    if (grad != nullptr) *grad = S(0.5) * std::tanh(S(0.5) * e) + S(0.5) - x3;
    return std::max(e, S(0)) - x3 * e + std::log1p(std::exp(-std::abs(e)));
}

template float bernoulli_nll<float>(float, float, float*);
template double bernoulli_nll<double>(double, double, double*);

template float mixture_nll<float>(const float*, int, float, float, float*);
template double mixture_nll<double>(const double*, int, double, double, double*);

template <class S>
struct Network<S>::Workspace {
    struct Layer {
        Mat<S> xin;     // layer input (after the previous layer's dropout)
        Mat<S> gates;   // 4H × N, post-activation i, f, o, g
        Mat<S> c, tc, h;
        Mat<S> drop;    // H × N inverted-dropout mask of this layer's output
        Mat<S> dgates;  // 4H × N, pre-activation gradients
    };
    Eigen::Index steps = -1, batch = -1;
    std::vector<Layer> layers;
    Mat<S> head_in, y, dy, dh, dh_next, dc_next, dc;
    Vec<S> bsum;
    // Step-by-step buffers.
    std::vector<Vec<S>> z;  // [input; h] per layer
    Vec<S> g;
    std::vector<PackedMatrix> packed;  // float only: the gate matrices and the head, for step()
};

template <class S>
Network<S>::Network(Shape shape) : shape_(shape), blocks_(parameter_layout(shape)),
                                   params_(parameter_count(shape), S(0)), ws_(std::make_unique<Workspace>()) {}
template <class S>
Network<S>::~Network() = default;
template <class S>
Network<S>::Network(const Network& o) : shape_(o.shape_), blocks_(o.blocks_), params_(o.params_), ws_(std::make_unique<Workspace>()) {}
template <class S>
Network<S>& Network<S>::operator=(const Network& o) {
    if (this != &o) {
        shape_ = o.shape_;
        blocks_ = o.blocks_;
        params_ = o.params_;
        ws_ = std::make_unique<Workspace>();
    }
    return *this;
}
template <class S>
Network<S>::Network(Network&&) noexcept = default;
template <class S>
Network<S>& Network<S>::operator=(Network&&) noexcept = default;

template <class S>
void Network<S>::initialise(std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    const double scale = 1.0 / std::sqrt(static_cast<double>(shape_.hidden));
    for (const ParamBlock& b : blocks_) {
        const bool bias = b.cols == 1;
        for (std::size_t i = 0; i < b.size(); ++i) params_[b.offset + i] = bias ? S(0) : static_cast<S>(scale * (2.0 * uniform01(rng) - 1.0));
        if (bias && b.name.starts_with("lstm")) {
            const auto H = static_cast<std::size_t>(shape_.hidden);
            for (std::size_t i = H; i < 2 * H; ++i) params_[b.offset + i] = S(1);  // forget gate: remember by default
        }
    }
}

template <class S>
S Network<S>::loss(const Batch<S>& bt, std::span<S> grad, std::span<S> input_grad, S keep, std::uint64_t dropout_seed) {
    using Eigen::Index;
    const Index I = shape_.inputs, H = shape_.hidden, O = shape_.outputs();
    const int K = shape_.mixtures;
    const int NL = shape_.layers;
    const Index B = bt.batch, T = bt.steps, N = B * T;
    const Index TW = shape_.targets();
    if (B < 1 || T < 1) throw std::invalid_argument("rmdn batch: steps and batch must be ≥ 1");
    if (static_cast<Index>(bt.inputs.size()) != I * N || static_cast<Index>(bt.targets.size()) != TW * N ||
        static_cast<Index>(bt.mask.size()) != N)
        throw std::invalid_argument("rmdn batch: inputs, targets or mask do not match steps × batch");
    if (!grad.empty() && grad.size() != params_.size()) throw std::invalid_argument("rmdn: gradient size mismatch");
    if (!input_grad.empty() && static_cast<Index>(input_grad.size()) != I * N)
        throw std::invalid_argument("rmdn: input gradient size mismatch");
    Workspace& ws = *ws_;
    if (ws.steps != T || ws.batch != B || static_cast<int>(ws.layers.size()) != NL) {
        ws.layers.assign(static_cast<std::size_t>(NL), {});
        for (auto& L : ws.layers) {
            L.gates.resize(4 * H, N);
            L.c.resize(H, N);
            L.tc.resize(H, N);
            L.h.resize(H, N);
            L.dgates.resize(4 * H, N);
        }
        ws.y.resize(O, N);
        ws.dy.resize(O, N);
        ws.dh.resize(H, N);
        ws.dh_next.resize(H, B);
        ws.dc_next.resize(H, B);
        ws.dc.resize(H, B);
        ws.steps = T;
        ws.batch = B;
    }
    const bool dropout = keep < S(1);
    const bool backward = !grad.empty() || !input_grad.empty();
    std::mt19937_64 rng(dropout_seed);
    auto block = [&](std::size_t i) { return blocks_[i]; };

    // Forward.
    for (int l = 0; l < NL; ++l) {
        auto& L = ws.layers[static_cast<std::size_t>(l)];
        const Index in = l == 0 ? I : H;
        const ParamBlock wb = block(2 * static_cast<std::size_t>(l));
        const ParamBlock bb = block(2 * static_cast<std::size_t>(l) + 1);
        MapCM<S> W(params_.data() + wb.offset, 4 * H, in + H);
        MapCV<S> b(params_.data() + bb.offset, 4 * H);
        if (l == 0) {
            L.xin = MapCM<S>(bt.inputs.data(), I, N);
        } else {
            const auto& P = ws.layers[static_cast<std::size_t>(l - 1)];
            L.xin = P.h;
            if (dropout) L.xin.array() *= P.drop.array();
        }
        L.gates.noalias() = W.leftCols(in) * L.xin;  // all time steps at once
        L.gates.colwise() += b;
        for (Index t = 0; t < T; ++t) {
            auto g = L.gates.middleCols(t * B, B);
            if (t > 0) g.noalias() += W.rightCols(H) * L.h.middleCols((t - 1) * B, B);
            sigmoid_in_place(g.topRows(3 * H).array());
            g.bottomRows(H).array() = g.bottomRows(H).array().tanh();
            auto c = L.c.middleCols(t * B, B);
            if (t > 0)
                c.array() = g.middleRows(H, H).array() * L.c.middleCols((t - 1) * B, B).array() +
                    g.topRows(H).array() * g.bottomRows(H).array();
            else
                c.array() = g.topRows(H).array() * g.bottomRows(H).array();
            auto tc = L.tc.middleCols(t * B, B);
            tc.array() = c.array().tanh();
            L.h.middleCols(t * B, B).array() = g.middleRows(2 * H, H).array() * tc.array();
        }
        if (dropout) {
            L.drop.resize(H, N);
            fill_dropout_mask(rng, static_cast<double>(keep), L.drop.data(), static_cast<std::size_t>(H * N));
        }
    }
    const auto& top = ws.layers.back();
    ws.head_in = top.h;
    if (dropout) ws.head_in.array() *= top.drop.array();
    const ParamBlock hw = block(2 * static_cast<std::size_t>(NL));
    const ParamBlock hb = block(2 * static_cast<std::size_t>(NL) + 1);
    MapCM<S> Wy(params_.data() + hw.offset, O, H);
    MapCV<S> by(params_.data() + hb.offset, O);
    ws.y.noalias() = Wy * ws.head_in;
    ws.y.colwise() += by;

    S count = 0;
    for (Index n = 0; n < N; ++n) count += bt.mask[static_cast<std::size_t>(n)];
    if (count <= S(0)) throw std::invalid_argument("rmdn batch: no real steps (mask is all zero)");
    S total = 0;
    for (Index n = 0; n < N; ++n) {
        const S m = bt.mask[static_cast<std::size_t>(n)];
        if (m == S(0)) {
            if (backward) ws.dy.col(n).setZero();
            continue;
        }
        const S x1 = bt.targets[static_cast<std::size_t>(TW * n)];
        const S x2 = bt.targets[static_cast<std::size_t>(TW * n + 1)];
        S* g = backward ? ws.dy.col(n).data() : nullptr;
        S l = mixture_nll<S>(ws.y.col(n).data(), K, x1, x2, g);
        if (shape_.pen_head)
            l += bernoulli_nll<S>(ws.y(6 * K, n), bt.targets[static_cast<std::size_t>(TW * n + 2)], g != nullptr ? g + 6 * K : nullptr);
        total += m * l;
        if (backward) ws.dy.col(n) *= m / count;
    }
    const S mean = total / count;
    if (!backward) return mean;

    // Backward.
    std::vector<S> scratch;
    std::span<S> gp = grad;
    if (gp.empty()) {
        scratch.assign(params_.size(), S(0));
        gp = scratch;
    }
    MapM<S>(gp.data() + hw.offset, O, H).noalias() = ws.dy * ws.head_in.transpose();
    // Sums into an aligned temporary: Eigen's reduction order depends on the destination's alignment.
    ws.bsum = ws.dy.rowwise().sum();
    MapV<S>(gp.data() + hb.offset, O) = ws.bsum;
    ws.dh.noalias() = Wy.transpose() * ws.dy;
    if (dropout) ws.dh.array() *= top.drop.array();
    for (int l = NL - 1; l >= 0; --l) {
        auto& L = ws.layers[static_cast<std::size_t>(l)];
        const Index in = l == 0 ? I : H;
        const ParamBlock wb = block(2 * static_cast<std::size_t>(l));
        const ParamBlock bb = block(2 * static_cast<std::size_t>(l) + 1);
        MapCM<S> W(params_.data() + wb.offset, 4 * H, in + H);
        ws.dh_next.setZero();
        ws.dc_next.setZero();
        for (Index t = T - 1; t >= 0; --t) {
            const auto g = L.gates.middleCols(t * B, B);
            auto dg = L.dgates.middleCols(t * B, B);
            const auto tc = L.tc.middleCols(t * B, B).array();
            const auto dht = ws.dh.middleCols(t * B, B).array() + ws.dh_next.array();
            const auto gi = g.topRows(H).array();
            const auto gf = g.middleRows(H, H).array();
            const auto go = g.middleRows(2 * H, H).array();
            const auto gg = g.bottomRows(H).array();
            dg.middleRows(2 * H, H).array() = (dht * tc) * go * (S(1) - go);
            ws.dc.array() = dht * go * (S(1) - tc * tc) + ws.dc_next.array();
            const auto dc = ws.dc.array();
            dg.topRows(H).array() = (dc * gg) * gi * (S(1) - gi);
            dg.bottomRows(H).array() = (dc * gi) * (S(1) - gg * gg);
            if (t > 0)
                dg.middleRows(H, H).array() = (dc * L.c.middleCols((t - 1) * B, B).array()) * gf * (S(1) - gf);
            else
                dg.middleRows(H, H).setZero();
            ws.dc_next.array() = dc * gf;
            if (t > 0) ws.dh_next.noalias() = W.rightCols(H).transpose() * dg;
        }
        MapM<S> dW(gp.data() + wb.offset, 4 * H, in + H);
        dW.leftCols(in).noalias() = L.dgates * L.xin.transpose();
        if (T > 1)
            dW.rightCols(H).noalias() = L.dgates.rightCols((T - 1) * B) * L.h.leftCols((T - 1) * B).transpose();
        else
            dW.rightCols(H).setZero();
        ws.bsum = L.dgates.rowwise().sum();
        MapV<S>(gp.data() + bb.offset, 4 * H) = ws.bsum;
        if (l > 0) {
            ws.dh.noalias() = W.leftCols(in).transpose() * L.dgates;
            if (dropout) ws.dh.array() *= ws.layers[static_cast<std::size_t>(l - 1)].drop.array();
        } else if (!input_grad.empty()) {
            MapM<S>(input_grad.data(), I, N).noalias() = W.leftCols(in).transpose() * L.dgates;
        }
    }
    return mean;
}

template <class S>
State<S> Network<S>::initial_state() const {
    const auto n = static_cast<std::size_t>(shape_.layers * shape_.hidden);
    if constexpr (std::is_same_v<S, float>) {
        // step() reads the weights as they are now (see rmdn.hpp).
        auto& packed = ws_->packed;
        packed.resize(static_cast<std::size_t>(shape_.layers) + 1);
        for (std::size_t l = 0; l <= static_cast<std::size_t>(shape_.layers); ++l) {
            const ParamBlock& w = blocks_[2 * l];
            pack(packed[l], params_.data() + w.offset, static_cast<Eigen::Index>(w.rows), static_cast<Eigen::Index>(w.cols));
        }
    }
    State<S> s;
    s.h.assign(n, S(0));
    s.c.assign(n, S(0));
    return s;
}

template <class S>
void Network<S>::step(State<S>& state, std::span<const S> x, std::span<S> out) {
    using Eigen::Index;
    const Index I = shape_.inputs, H = shape_.hidden, O = shape_.outputs();
    const int NL = shape_.layers;
    if (static_cast<Index>(x.size()) != I || static_cast<Index>(out.size()) != O ||
        state.h.size() != static_cast<std::size_t>(NL * H) || state.c.size() != state.h.size())
        throw std::invalid_argument("rmdn step: input, output or state size mismatch");
    Workspace& ws = *ws_;
    if constexpr (std::is_same_v<S, float>) {
        if (ws.packed.size() != static_cast<std::size_t>(NL) + 1) throw std::logic_error("rmdn step: call initial_state() first");
    }
    if (static_cast<int>(ws.z.size()) != NL) {
        ws.z.assign(static_cast<std::size_t>(NL), {});
        for (int l = 0; l < NL; ++l) ws.z[static_cast<std::size_t>(l)].resize((l == 0 ? I : H) + H);
        ws.g.resize(4 * H);
    }
    for (int l = 0; l < NL; ++l) {
        const Index in = l == 0 ? I : H;
        auto& z = ws.z[static_cast<std::size_t>(l)];
        MapV<S> h(state.h.data() + l * H, H);
        MapV<S> c(state.c.data() + l * H, H);
        if (l == 0)
            z.head(in) = MapCV<S>(x.data(), I);
        else
            z.head(in) = MapCV<S>(state.h.data() + (l - 1) * H, H);
        z.tail(H) = h;
        const ParamBlock wb = blocks_[2 * static_cast<std::size_t>(l)];
        const ParamBlock bb = blocks_[2 * static_cast<std::size_t>(l) + 1];
        if constexpr (std::is_same_v<S, float>) {
            gemv_packed(ws.packed[static_cast<std::size_t>(l)], z.data(), params_.data() + bb.offset, ws.g.data());  // all gates
        } else {
            ws.g.noalias() = MapCM<S>(params_.data() + wb.offset, 4 * H, in + H) * z;
            ws.g += MapCV<S>(params_.data() + bb.offset, 4 * H);
        }
        sigmoid_in_place(ws.g.head(3 * H).array());
        ws.g.tail(H).array() = ws.g.tail(H).array().tanh();
        c = ws.g.segment(H, H).cwiseProduct(c) + ws.g.head(H).cwiseProduct(ws.g.tail(H));
        h.array() = ws.g.segment(2 * H, H).array() * c.array().tanh();
    }
    const ParamBlock hw = blocks_[2 * static_cast<std::size_t>(NL)];
    const ParamBlock hb = blocks_[2 * static_cast<std::size_t>(NL) + 1];
    if constexpr (std::is_same_v<S, float>) {
        gemv_packed(ws.packed[static_cast<std::size_t>(NL)], state.h.data() + (NL - 1) * H, params_.data() + hb.offset, out.data());
    } else {
        MapV<S> y(out.data(), O);
        y.noalias() = MapCM<S>(params_.data() + hw.offset, O, H) * MapCV<S>(state.h.data() + (NL - 1) * H, H);
        y += MapCV<S>(params_.data() + hb.offset, O);
    }
}

template class Network<float>;
template class Network<double>;

}  // namespace ductus::rmdn
