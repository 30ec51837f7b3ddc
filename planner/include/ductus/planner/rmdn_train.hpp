#pragma once
// Training the RMDN: Adam (default hyper-parameters), global L2-norm clipping, truncated BPTT over
// windows of length L with 50 % overlap (state reset at every window, so no state crosses a
// sequence), seeded shuffling, a validation split and early stopping on the validation NLL.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "ductus/planner/rmdn.hpp"

namespace ductus::rmdn {

/// One training sequence, already normalised: `inputs` has Shape::inputs values per step,
/// `targets` target_width (Shape::targets()) per step.
struct Sequence {
    std::vector<float> inputs;
    std::vector<float> targets;
    int target_width = 2;
    [[nodiscard]] int steps() const { return static_cast<int>(targets.size() / static_cast<std::size_t>(target_width)); }
};

struct TrainConfig {
    int seq_length = 15;               ///< L, window length for truncated BPTT
    int batch = 32;
    int epochs = 30;
    double learning_rate = 1e-3;       ///< Adam's default
    double clip_norm = 10.0;           ///< global L2 norm of the gradient
    double keep = 0.9;                 ///< dropout keep probability
    double validation_fraction = 0.1;  ///< share of sequences held out
    int patience = 8;                  ///< epochs without validation improvement before stopping
    std::uint64_t seed = 1;
    int threads = 1;  ///< data-parallel workers (train_step); the result does not depend on it
    /// A fresh training tries this many initialisations for trial_epochs() each (the same split and
    /// batch order) and goes on with the one of the best validation NLL: a run whose start lands in
    /// a slow basin is left behind early instead of being trained to its end. 1 = the seed's only
    /// (`ductus train` tries 3 unless --initialisations says otherwise).
    int initialisations = 1;
    /// Epochs per tried initialisation: a tenth of the epochs, between 1 and 20.
    [[nodiscard]] int trial_epochs() const { return std::clamp(epochs / 10, 1, 20); }
};

/// Adam with β1 = 0.9, β2 = 0.999, ε = 1e-8.
struct Adam {
    std::vector<float> m, v;
    std::int64_t t = 0;
    void step(std::span<float> params, std::span<const float> grad, double learning_rate);
};

/// Scales `grad` so its L2 norm is at most `max_norm`; returns the norm before scaling.
double clip_global_norm(std::span<float> grad, double max_norm);

/// A window of a sequence: steps [start, start + length).
struct Window {
    std::size_t sequence = 0;
    int start = 0;
    int length = 0;
};
/// Windows of length L with stride L/2 covering every step; a sequence shorter than L is one window.
std::vector<Window> make_windows(const std::vector<Sequence>& sequences, int length);

/// Mean per-step NLL of whole sequences (state reset per sequence, no dropout), in chunks of 64
/// sequences spread over `threads` workers; chunk results are summed in order, so the value does
/// not depend on `threads`.
double evaluate_nll(Network<float>& net, const std::vector<Sequence>& sequences, int threads = 1);

/// Windows per shard of a training batch. A batch is cut into shards of this many windows whatever
/// the thread count, each shard's loss and gradient are computed on its own (on any thread), and
/// the gradients are combined in shard order: the same seed gives the same model with any number
/// of threads. Threads beyond the shard count (batch 32: 2 shards) stay idle.
inline constexpr int kShardWindows = 16;

/// What train_step keeps between calls: the combined gradient, one gradient per shard, and one
/// network replica per extra thread (its own workspace; the parameters are copied in every step).
struct StepScratch {
    struct Buffers {
        std::vector<float> x, y, mask;
    };
    std::vector<float> grad;
    std::vector<Buffers> buffers;  ///< one batch per worker
    std::vector<std::vector<float, AlignedAllocator<float>>> shard_grads;
    std::vector<Network<float>> replicas;
};

/// One training step on `windows` (≤ batch): forward and backward per shard on up to
/// config.threads threads, the shard gradients weighted by their real steps, clip, Adam. Returns
/// the batch loss (mean over real steps).
double train_step(Network<float>& net, Adam& adam, const std::vector<Sequence>& sequences, std::span<const Window> windows,
                  const TrainConfig& config, std::uint64_t dropout_seed, StepScratch& scratch);

struct EpochReport {
    int epoch = 0;  ///< 1-based, counting resumed epochs
    int epochs = 0;
    double train_loss = 0;
    double validation_loss = 0;
    bool improved = false;
    double fraction = 0;  ///< progress within the epoch, for progress bars
    int trial = 0;        ///< 1-based while initialisations are tried (TrainConfig::initialisations), else 0
    int trials = 0;       ///< initialisations tried (0 when none were)
    int trial_epochs = 0; ///< epochs each was tried for
};

/// Everything needed to continue training exactly where it stopped.
struct TrainerState {
    Adam adam;
    int epoch = 0;  ///< completed epochs
    std::vector<float> best_params;
    double best_validation = 0;
    int bad_epochs = 0;
    std::string rng;  ///< std::mt19937_64 state in its standard text form
};

class Trainer {
public:
    /// Splits `sequences` into training and validation sets (seeded) unless `validation` is given.
    Trainer(Network<float>& net, std::vector<Sequence> sequences, const TrainConfig& config);

    /// Runs until config.epochs, early stopping, or `stop` becomes true (checked between batches;
    /// the interrupted epoch is discarded so a resumed run repeats it). `progress` is called during
    /// and after each epoch. Returns true when training finished (not interrupted). On finish the
    /// network holds the best parameters by validation NLL.
    bool run(const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop = nullptr);

    [[nodiscard]] const TrainerState& state() const { return state_; }
    void restore(TrainerState state);
    [[nodiscard]] double best_validation() const { return state_.best_validation; }
    [[nodiscard]] std::size_t training_sequences() const { return train_.size(); }
    [[nodiscard]] std::size_t validation_sequences() const { return validation_.size(); }

private:
    Network<float>& net_;
    TrainConfig config_;
    std::vector<Sequence> train_, validation_;
    TrainerState state_;
};

}  // namespace ductus::rmdn
