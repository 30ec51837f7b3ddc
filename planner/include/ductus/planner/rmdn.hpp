#pragma once
// The recurrent mixture density network (DESIGN §5): stacked LSTM layers (input, forget, output
// gates, no peepholes) and a bivariate Gaussian mixture head. Parameters live in one flat vector so
// the optimiser, gradient clipping, checkpoints and the gradient check treat them uniformly; the
// implementation maps views of it onto Eigen matrices (Eigen stays a private dependency).
//
// Scalar is float (training, sampling) or double (the gradient check); both are instantiated.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <span>
#include <string>
#include <vector>

namespace ductus::rmdn {

/// 64-byte aligned storage for parameters: Eigen's vectorised loops split work by the address's
/// alignment, so a fixed alignment keeps results bit-identical between copies of a network.
template <class T>
struct AlignedAllocator {
    using value_type = T;
    AlignedAllocator() = default;
    template <class U>
    AlignedAllocator(const AlignedAllocator<U>&) {}
    T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{64})); }
    void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t{64}); }
    friend bool operator==(const AlignedAllocator&, const AlignedAllocator&) { return true; }
};

struct Shape {
    int inputs = 5;     ///< DPP: [Δv (2), pen-up, Δt_prev, θ_prev]
    int hidden = 400;   ///< LSTM units per layer
    int layers = 2;
    int mixtures = 20;  ///< K; the head has 6K outputs (+1 with pen_head)
    bool pen_head = false;  ///< VTP: a Bernoulli pen-up logit ê after the mixture (BCE with logits)
    /// VTP: style-code inputs appended to every step's input (rmdn_vtp.hpp, style_code); 0 for none.
    /// They are part of `inputs` (3 + style for a VTP).
    int style = 0;
    [[nodiscard]] int outputs() const { return 6 * mixtures + (pen_head ? 1 : 0); }
    /// Target values per step: (x1, x2), plus the pen-up flag x3 ∈ {0, 1} with pen_head.
    [[nodiscard]] int targets() const { return pen_head ? 3 : 2; }
    friend bool operator==(const Shape&, const Shape&) = default;
};

/// One parameter block of the flat vector: a column-major rows × cols matrix at `offset`.
struct ParamBlock {
    std::string name;  ///< "lstm0.W" [4H × (I_l + H)], "lstm0.b" [4H], …, "head.W" [6K × H], "head.b" [6K]
    std::size_t offset = 0;
    std::size_t rows = 0;
    std::size_t cols = 0;
    [[nodiscard]] std::size_t size() const { return rows * cols; }
};

/// Parameter blocks implied by a shape, in storage order. Gate rows are ordered i, f, o, g.
std::vector<ParamBlock> parameter_layout(const Shape& shape);
std::size_t parameter_count(const Shape& shape);

/// A batch of equal-length windows. Column t·batch + b holds step t of window b (so one time step
/// is a contiguous block of columns). mask[t·batch + b] is 1 for real steps and 0 for padding;
/// padding only ever follows real steps, so it never influences them.
template <class S>
struct Batch {
    int steps = 0;
    int batch = 0;
    std::span<const S> inputs;   ///< inputs × steps·batch
    std::span<const S> targets;  ///< Shape::targets() × steps·batch
    std::span<const S> mask;     ///< steps·batch
};

/// Recurrent state for step-by-step use (sampling, priming): h and c of every layer.
template <class S>
struct State {
    std::vector<S, AlignedAllocator<S>> h;  ///< layers × hidden
    std::vector<S, AlignedAllocator<S>> c;
};

template <class S>
class Network {
public:
    explicit Network(Shape shape);
    ~Network();
    Network(const Network&);
    Network& operator=(const Network&);
    Network(Network&&) noexcept;
    Network& operator=(Network&&) noexcept;

    [[nodiscard]] const Shape& shape() const { return shape_; }
    [[nodiscard]] const std::vector<ParamBlock>& blocks() const { return blocks_; }
    [[nodiscard]] std::span<S> params() { return params_; }
    [[nodiscard]] std::span<const S> params() const { return params_; }

    /// Uniform ±1/√H weights, zero biases except the forget gate (1), from a seeded generator.
    void initialise(std::uint64_t seed);

    /// Mean negative log-likelihood over the real steps of the batch (with pen_head: the mixture NLL
    /// plus the pen-up BCE per step). When `grad` is non-empty
    /// (size = params) it receives ∂loss/∂params (overwritten); `input_grad` (size = inputs) gets
    /// ∂loss/∂inputs. keep < 1 applies inverted dropout to each layer's output with masks drawn
    /// from `dropout_seed` (training only; pass keep = 1 to evaluate).
    S loss(const Batch<S>& batch, std::span<S> grad = {}, std::span<S> input_grad = {}, S keep = S(1),
           std::uint64_t dropout_seed = 0);

    /// A zero state. It also takes the snapshot of the weights that step() reads (a packed copy
    /// for speed), so call it again after changing the parameters.
    [[nodiscard]] State<S> initial_state() const;
    /// One step at batch 1: consumes x (size inputs), updates `state`, writes the head outputs (outputs()).
    /// Allocation-free after the first call. Requires a prior initial_state().
    void step(State<S>& state, std::span<const S> x, std::span<S> out);

private:
    struct Workspace;
    Shape shape_;
    std::vector<ParamBlock> blocks_;
    std::vector<S, AlignedAllocator<S>> params_;
    std::unique_ptr<Workspace> ws_;
};

extern template class Network<float>;
extern template class Network<double>;

/// Negative log-likelihood of (x1, x2) under the mixture in `y` = [μ1 K | μ2 K | σ̂1 K | σ̂2 K | ρ̂ K | π̂ K],
/// in the stable log-sum-exp form of DESIGN §5. When `grad` is non-null it receives ∂L/∂y (6K).
/// x1 = NaN means x1 is unknown: L is then the NLL of x2 under the marginal mixture of N(μ2, σ2).
template <class S>
S mixture_nll(const S* y, int mixtures, S x1, S x2, S* grad);

/// Binary cross-entropy of the flag x3 ∈ [0, 1] under the logit ê, in the stable form
/// max(ê, 0) − x3 ê + log(1 + e^{−|ê|}). When `grad` is non-null it receives ∂L/∂ê = σ(ê) − x3.
template <class S>
S bernoulli_nll(S logit, S x3, S* grad);

}  // namespace ductus::rmdn
