// Training loop for the RMDN: windows, batches, Adam, clipping, validation and early stopping.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include <exception>
#include <thread>

#include "ductus/planner/rmdn_train.hpp"
#include "rmdn_random.hpp"

namespace ductus::rmdn {
namespace {

// Fisher–Yates with our own index draw: std::shuffle's algorithm is implementation-defined.
template <class T>
void seeded_shuffle(std::vector<T>& v, std::mt19937_64& rng) {
    for (std::size_t i = v.size(); i > 1; --i) {
        const auto j = static_cast<std::size_t>(uniform01(rng) * static_cast<double>(i));
        std::swap(v[i - 1], v[std::min(j, i - 1)]);
    }
}

using BatchBuffers = StepScratch::Buffers;

Batch<float> fill_batch(BatchBuffers& buf, const std::vector<Sequence>& seqs, std::span<const Window> windows, int steps,
                        int inputs, int target_width) {
    const auto B = windows.size();
    const auto N = B * static_cast<std::size_t>(steps);
    const auto I = static_cast<std::size_t>(inputs);
    buf.x.assign(N * I, 0.0f);
    const auto TW = static_cast<std::size_t>(target_width);
    buf.y.assign(N * TW, 0.0f);
    buf.mask.assign(N, 0.0f);
    for (std::size_t b = 0; b < B; ++b) {
        const Window& w = windows[b];
        const Sequence& s = seqs[w.sequence];
        for (int t = 0; t < w.length; ++t) {
            const std::size_t col = static_cast<std::size_t>(t) * B + b;
            const std::size_t src = static_cast<std::size_t>(w.start + t);
            std::copy_n(s.inputs.begin() + static_cast<std::ptrdiff_t>(src * I), I, buf.x.begin() + static_cast<std::ptrdiff_t>(col * I));
            if (static_cast<std::size_t>(s.target_width) != TW)
                throw std::invalid_argument("rmdn: a sequence's target width does not match the network's head");
            std::copy_n(s.targets.begin() + static_cast<std::ptrdiff_t>(src * TW), TW, buf.y.begin() + static_cast<std::ptrdiff_t>(col * TW));
            buf.mask[col] = 1.0f;
        }
    }
    return {steps, static_cast<int>(B), buf.x, buf.y, buf.mask};
}

int window_steps(std::span<const Window> windows) {
    int steps = 0;
    for (const Window& w : windows) steps = std::max(steps, w.length);
    return steps;
}

double real_steps(std::span<const Window> windows) {
    double n = 0;
    for (const Window& w : windows) n += w.length;
    return n;
}

// Runs job(task, worker) for task = 0 … tasks−1 on `workers` threads (worker 0 is the caller);
// task t runs on worker t mod workers. The first exception is rethrown after all have joined.
template <class F>
void run_parallel(std::size_t tasks, std::size_t workers, F&& job) {
    workers = std::max<std::size_t>(1, std::min(workers, tasks));
    std::vector<std::exception_ptr> errors(workers);
    auto body = [&](std::size_t w) {
        try {
            for (std::size_t t = w; t < tasks; t += workers) job(t, w);
        } catch (...) {
            errors[w] = std::current_exception();
        }
    };
    std::vector<std::thread> pool;
    for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(body, w);
    body(0);
    for (std::thread& t : pool) t.join();
    for (const auto& e : errors)
        if (e) std::rethrow_exception(e);
}

// Network copies for workers 1 … workers−1 holding the parameters of `net`.
void sync_replicas(std::vector<Network<float>>& replicas, const Network<float>& net, std::size_t workers) {
    const std::size_t need = workers > 0 ? workers - 1 : 0;
    while (replicas.size() > need) replicas.pop_back();
    for (auto& r : replicas)
        if (!(r.shape() == net.shape())) r = net;
    while (replicas.size() < need) replicas.push_back(net);
    for (auto& r : replicas) std::copy(net.params().begin(), net.params().end(), r.params().begin());
}

}  // namespace

void Adam::step(std::span<float> params, std::span<const float> grad, double learning_rate) {
    constexpr double b1 = 0.9, b2 = 0.999, eps = 1e-8;
    if (m.size() != params.size()) {
        m.assign(params.size(), 0.0f);
        v.assign(params.size(), 0.0f);
        t = 0;
    }
    ++t;
    const double c1 = 1.0 - std::pow(b1, static_cast<double>(t));
    const double c2 = 1.0 - std::pow(b2, static_cast<double>(t));
    const auto step_size = static_cast<float>(learning_rate * std::sqrt(c2) / c1);
    const auto e = static_cast<float>(eps * std::sqrt(c2));  // ε on the bias-corrected scale
    const auto fb1 = static_cast<float>(b1), fb2 = static_cast<float>(b2);
    for (std::size_t i = 0; i < params.size(); ++i) {
        m[i] = fb1 * m[i] + (1.0f - fb1) * grad[i];
        v[i] = fb2 * v[i] + (1.0f - fb2) * grad[i] * grad[i];
        params[i] -= step_size * m[i] / (std::sqrt(v[i]) + e);
    }
}

double clip_global_norm(std::span<float> grad, double max_norm) {
    double sq = 0.0;
    for (float g : grad) sq += static_cast<double>(g) * g;
    const double n = std::sqrt(sq);
    if (n > max_norm && n > 0.0) {
        const auto s = static_cast<float>(max_norm / n);
        for (float& g : grad) g *= s;
    }
    return n;
}

std::vector<Window> make_windows(const std::vector<Sequence>& sequences, int length) {
    if (length < 2) throw std::invalid_argument("window length must be ≥ 2");
    const int stride = length / 2;
    std::vector<Window> out;
    for (std::size_t s = 0; s < sequences.size(); ++s) {
        const int n = sequences[s].steps();
        if (n == 0) continue;
        if (n <= length) {
            out.push_back({s, 0, n});
            continue;
        }
        for (int start = 0;; start += stride) {
            if (start + length >= n) {
                out.push_back({s, n - length, length});  // the last window ends with the sequence
                break;
            }
            out.push_back({s, start, length});
        }
    }
    return out;
}

double evaluate_nll(Network<float>& net, const std::vector<Sequence>& sequences, int threads) {
    std::vector<Window> windows;
    for (std::size_t s = 0; s < sequences.size(); ++s)
        if (sequences[s].steps() > 0) windows.push_back({s, 0, sequences[s].steps()});
    if (windows.empty()) throw std::invalid_argument("evaluate_nll: no steps");
    constexpr std::size_t chunk = 64;
    const std::size_t chunks = (windows.size() + chunk - 1) / chunk;
    const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(std::max(1, threads)), chunks);
    std::vector<Network<float>> replicas;
    sync_replicas(replicas, net, workers);
    std::vector<BatchBuffers> buffers(workers);
    std::vector<double> totals(chunks);
    run_parallel(chunks, workers, [&](std::size_t c, std::size_t w) {
        const std::span<const Window> part(windows.data() + c * chunk, std::min(chunk, windows.size() - c * chunk));
        Network<float>& n = w == 0 ? net : replicas[w - 1];
        const Batch<float> b = fill_batch(buffers[w], sequences, part, window_steps(part), n.shape().inputs, n.shape().targets());
        totals[c] = static_cast<double>(n.loss(b)) * real_steps(part);
    });
    double total = 0.0;
    for (double t : totals) total += t;
    return total / real_steps(windows);
}

double train_step(Network<float>& net, Adam& adam, const std::vector<Sequence>& sequences, std::span<const Window> windows,
                  const TrainConfig& config, std::uint64_t dropout_seed, StepScratch& scratch) {
    if (windows.empty()) throw std::invalid_argument("train_step: no windows");
    const std::size_t P = net.params().size();
    const auto S = static_cast<std::size_t>(kShardWindows);
    const std::size_t shards = (windows.size() + S - 1) / S;
    const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(std::max(1, config.threads)), shards);
    sync_replicas(scratch.replicas, net, workers);
    scratch.shard_grads.resize(shards);
    auto& buffers = scratch.buffers;
    if (buffers.size() < workers) buffers.resize(workers);
    std::vector<double> losses(shards), counts(shards);
    run_parallel(shards, workers, [&](std::size_t s, std::size_t w) {
        const std::span<const Window> part = windows.subspan(s * S, std::min(S, windows.size() - s * S));
        Network<float>& n = w == 0 ? net : scratch.replicas[w - 1];
        auto& g = scratch.shard_grads[s];
        g.resize(P);
        const Batch<float> b = fill_batch(buffers[w], sequences, part, window_steps(part), n.shape().inputs, n.shape().targets());
        // Each shard draws its own dropout masks from a seed fixed by the batch seed and the shard.
        const std::uint64_t seed = dropout_seed + 0x9e3779b97f4a7c15ULL * s;
        losses[s] = static_cast<double>(n.loss(b, g, {}, static_cast<float>(config.keep), seed));
        counts[s] = real_steps(part);
    });
    double total = 0.0, count = 0.0;
    for (std::size_t s = 0; s < shards; ++s) {
        total += losses[s] * counts[s];
        count += counts[s];
    }
    const double loss = total / count;
    if (!std::isfinite(loss)) throw std::runtime_error("training diverged: the loss is not finite");
    // The batch gradient is the real-step-weighted mean of the shard gradients, summed in order.
    scratch.grad.resize(P);
    if (shards == 1) {
        std::copy(scratch.shard_grads[0].begin(), scratch.shard_grads[0].end(), scratch.grad.begin());
    } else {
        std::vector<float> weight(shards);
        for (std::size_t s = 0; s < shards; ++s) weight[s] = static_cast<float>(counts[s] / count);
        for (std::size_t i = 0; i < P; ++i) {
            float sum = 0.0f;
            for (std::size_t s = 0; s < shards; ++s) sum += weight[s] * scratch.shard_grads[s][i];
            scratch.grad[i] = sum;
        }
    }
    clip_global_norm(scratch.grad, config.clip_norm);
    adam.step(net.params(), scratch.grad, config.learning_rate);
    return loss;
}

Trainer::Trainer(Network<float>& net, std::vector<Sequence> sequences, const TrainConfig& config)
    : net_(net), config_(config) {
    if (sequences.empty()) throw std::invalid_argument("no training sequences");
    std::mt19937_64 split_rng(config.seed ^ 0x5eed5eed5eedULL);
    std::vector<std::size_t> order(sequences.size());
    std::iota(order.begin(), order.end(), 0);
    seeded_shuffle(order, split_rng);
    std::size_t n_val = 0;
    if (sequences.size() >= 2 && config.validation_fraction > 0.0)
        n_val = std::clamp<std::size_t>(static_cast<std::size_t>(std::lround(config.validation_fraction * static_cast<double>(sequences.size()))), 1,
                                        sequences.size() - 1);
    for (std::size_t i = 0; i < order.size(); ++i)
        (i < n_val ? validation_ : train_).push_back(std::move(sequences[order[i]]));
    state_.best_validation = std::numeric_limits<double>::infinity();
}

void Trainer::restore(TrainerState state) {
    if (!state.best_params.empty() && state.best_params.size() != net_.params().size())
        throw std::invalid_argument("checkpoint does not match the network's parameter count");
    state_ = std::move(state);
}

bool Trainer::run(const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop) {
    StepScratch scratch;
    const int L = config_.seq_length;
    double last_validation = std::numeric_limits<double>::quiet_NaN();  // shown while an epoch runs
    while (state_.epoch < config_.epochs && (state_.bad_epochs < config_.patience || state_.epoch == 0)) {
        std::mt19937_64 rng(config_.seed);
        if (!state_.rng.empty()) {
            std::istringstream in(state_.rng);
            in >> rng;
        }
        // Snapshot: an interrupted epoch is rolled back so a resumed run repeats it exactly.
        const std::vector<float> params_before(net_.params().begin(), net_.params().end());
        const Adam adam_before = state_.adam;
        std::vector<Window> windows = make_windows(train_, L);
        seeded_shuffle(windows, rng);
        double total = 0.0;
        double count = 0.0;
        const auto B = static_cast<std::size_t>(std::max(1, config_.batch));
        for (std::size_t i = 0; i < windows.size(); i += B) {
            if (stop != nullptr && stop->load()) {
                std::copy(params_before.begin(), params_before.end(), net_.params().begin());
                state_.adam = adam_before;
                return false;
            }
            const std::span<const Window> w(windows.data() + i, std::min(B, windows.size() - i));
            const double n = real_steps(w);
            total += train_step(net_, state_.adam, train_, w, config_, rng(), scratch) * n;
            count += n;
            if (progress) {
                EpochReport r;
                r.epoch = state_.epoch + 1;
                r.epochs = config_.epochs;
                r.train_loss = total / count;
                r.validation_loss = last_validation;
                r.fraction = static_cast<double>(i + w.size()) / static_cast<double>(windows.size());
                progress(r);
            }
        }
        EpochReport r;
        r.epoch = ++state_.epoch;
        r.epochs = config_.epochs;
        r.train_loss = total / count;
        r.validation_loss = validation_.empty() ? r.train_loss : evaluate_nll(net_, validation_, config_.threads);
        r.fraction = 1.0;
        last_validation = r.validation_loss;
        if (r.validation_loss < state_.best_validation) {
            state_.best_validation = r.validation_loss;
            state_.best_params.assign(net_.params().begin(), net_.params().end());
            state_.bad_epochs = 0;
            r.improved = true;
        } else {
            ++state_.bad_epochs;
        }
        std::ostringstream out;
        out << rng;
        state_.rng = out.str();
        if (progress) progress(r);
    }
    if (!state_.best_params.empty()) std::copy(state_.best_params.begin(), state_.best_params.end(), net_.params().begin());
    return true;
}

}  // namespace ductus::rmdn
