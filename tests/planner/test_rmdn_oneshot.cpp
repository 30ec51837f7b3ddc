// One-shot style learning (paper §4.2), CI-sized: a small DPP trained on augmentations of one
// letter by one writer prefers that writer's held-out variations, and predicts that writer's
// dynamics for targets it has never seen (the other writer's letter). Run over every letter where
// the two writers' styles differ measurably, each with fixed seeds.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "ductus/planner/augment.hpp"
#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/rmdn_dpp.hpp"

using namespace ductus;
using namespace ductus::rmdn;

namespace {

Plan letter(const std::string& writer, const std::string& name) {
    const std::string path = std::string(DUCTUS_SHARED_DATA_DIR) + "/handwriting/" + writer + "/" + name + ".gml";
    return reconstruct(read_drawing_file(path)).plan;
}

// Style statistics: mean Δt over strokes that have an onset offset (not the first of a gesture)
// and mean |θ| (the sign of θ follows the drawing direction, not the style).
struct Style {
    double dt = 0, abs_theta = 0;
};
Style style_of(const std::vector<Plan>& plans) {
    Style s;
    double ndt = 0, nth = 0;
    for (const Plan& p : plans)
        for (const Gesture& g : p.gestures)
            for (std::size_t i = 0; i < g.strokes.size(); ++i) {
                if (i > 0) {
                    s.dt += g.strokes[i].dt;
                    ++ndt;
                }
                s.abs_theta += std::abs(g.strokes[i].theta);
                ++nth;
            }
    s.dt /= ndt;
    s.abs_theta /= nth;
    return s;
}

struct OneShot {
    double nll_jules = 0, nll_max = 0;
    Style predicted, jules, max;
    [[nodiscard]] bool dt_closer() const { return std::abs(predicted.dt - jules.dt) < std::abs(predicted.dt - max.dt); }
    [[nodiscard]] bool theta_closer() const {
        return std::abs(predicted.abs_theta - jules.abs_theta) < std::abs(predicted.abs_theta - max.abs_theta);
    }
};

OneShot one_shot(const std::string& name) {
    const Plan jules = letter("jules", name);
    const Plan max = letter("max", name);
    std::vector<Plan> train = augment(jules, 160, 1);
    train.push_back(jules);
    TrainConfig c;
    c.seq_length = 15;
    c.batch = 16;
    c.epochs = 12;
    c.patience = 4;
    c.learning_rate = 3e-3;
    c.seed = 7;
    DppTraining t = train_dpp(train, Shape{5, 64, 2, 5}, c);
    REQUIRE(t.finished);
    OneShot r;
    r.nll_jules = dpp_nll(t.model, augment(jules, 30, 2));
    r.nll_max = dpp_nll(t.model, augment(max, 30, 3));
    // New targets: max's letter. Sampled predictions, several seeds.
    std::vector<Plan> predicted;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) predicted.push_back(predict_dynamics(t.model, max, PredictOptions{seed, 0.0, nullptr, false}));
    for (const Plan& p : predicted) CHECK_NOTHROW(validate(p));
    r.predicted = style_of(predicted);
    r.jules = style_of({jules});
    r.max = style_of({max});
    return r;
}

}  // namespace

TEST_CASE("one-shot: a DPP trained on one letter by jules prefers jules' dynamics to max's", "[rmdn][oneshot]") {
    // Letters whose two versions differ by at least 0.04 in both statistics (mean Δt over strokes
    // with an onset offset, mean |θ|); elsewhere (K: Δt 0.839 vs 0.826, R: 0.842 vs 0.838, …)
    // "closer to jules" is decided by noise far below the model's error. The list is computed from
    // the data, not chosen by outcome.
    std::vector<std::string> names;
    for (char ch = 'A'; ch <= 'Z'; ++ch) {
        const std::string n(1, ch);
        const Style j = style_of({letter("jules", n)}), m = style_of({letter("max", n)});
        if (std::abs(j.dt - m.dt) >= 0.04 && std::abs(j.abs_theta - m.abs_theta) >= 0.04) names.push_back(n);
    }
    INFO("letters: " << names.size());
    REQUIRE(names.size() >= 8);
    int both = 0;
    double margin_dt = 0, margin_theta = 0;
    for (const std::string& n : names) {
        const OneShot r = one_shot(n);
        INFO("letter " << n << ": held-out NLL jules " << r.nll_jules << ", max " << r.nll_max);
        INFO("mean Δt: predicted " << r.predicted.dt << ", jules " << r.jules.dt << ", max " << r.max.dt);
        INFO("mean |θ|: predicted " << r.predicted.abs_theta << ", jules " << r.jules.abs_theta << ", max " << r.max.abs_theta);
        if (std::getenv("DUCTUS_ONESHOT_TABLE") != nullptr)
            std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n", n.c_str(), r.nll_jules, r.nll_max, r.predicted.dt,
                        r.jules.dt, r.max.dt, r.predicted.abs_theta, r.jules.abs_theta, r.max.abs_theta);
        CHECK(r.nll_jules < r.nll_max);
        both += r.dt_closer() && r.theta_closer() ? 1 : 0;
        margin_dt += std::abs(r.predicted.dt - r.max.dt) - std::abs(r.predicted.dt - r.jules.dt);
        margin_theta += std::abs(r.predicted.abs_theta - r.max.abs_theta) - std::abs(r.predicted.abs_theta - r.jules.abs_theta);
    }
    // Measured: 9 of the 10 letters in both statistics (C's predicted Δt and |θ| sit nearer max's);
    // 7–9 of 10 with training seeds 1, 2, 3, 4 and 7.
    const auto n = static_cast<double>(names.size());
    INFO("letters closer to jules in both statistics: " << both << " of " << names.size());
    CHECK(both >= static_cast<int>(0.7 * n));
    // On average over the letters, the predictions are closer to jules in each statistic, by a
    // margin (distance to max minus distance to jules; measured per letter, over those seeds:
    // Δt 0.037–0.056, |θ| 0.093–0.110).
    INFO("mean margins: Δt " << margin_dt / n << ", |θ| " << margin_theta / n);
    CHECK(margin_dt / n > 0.02);
    CHECK(margin_theta / n > 0.05);
}
