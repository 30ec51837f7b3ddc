// RMDN training on a synthetic task with a known answer, determinism per seed, checkpoint resume,
// and the model file's error reporting.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <random>

#include "ductus/planner/errors.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"

using namespace ductus;
using namespace ductus::rmdn;
using Catch::Matchers::Contains;

namespace {

// The known answer: θ and Δt are fixed functions of the direction of Δv.
double true_theta(Vec2 dv) { return 0.6 * std::sin(std::atan2(dv.y, dv.x)); }
double true_dt(Vec2 dv) { return 0.45 + 0.15 * std::cos(std::atan2(dv.y, dv.x)); }

std::vector<Plan> synthetic_plans(int count, std::uint64_t seed, double noise) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> step(-10.0, 10.0);
    std::normal_distribution<double> n(0.0, noise);
    std::vector<Plan> plans;
    for (int p = 0; p < count; ++p) {
        Plan plan;
        for (int g = 0; g < 2; ++g) {
            Gesture ges;
            ges.targets.push_back({step(rng), step(rng)});
            for (int i = 0; i < 6; ++i) {
                Vec2 dv{step(rng), step(rng)};
                if (norm(dv) < 1.0) dv = {3.0, 1.0};
                ges.targets.push_back(ges.targets.back() + dv);
                ges.strokes.push_back({true_dt(dv) + n(rng), true_theta(dv) + n(rng)});
            }
            plan.gestures.push_back(ges);
        }
        plans.push_back(plan);
    }
    return plans;
}

TrainConfig small_config() {
    TrainConfig c;
    c.seq_length = 8;
    c.batch = 16;
    c.epochs = 40;
    c.keep = 1.0;
    c.patience = 40;
    c.learning_rate = 3e-3;
    c.seed = 4;
    return c;
}

const Shape kSmall{5, 32, 2, 3};

}  // namespace

TEST_CASE("a DPP learns a known function of the target displacement", "[rmdn][train]") {
    const auto train = synthetic_plans(240, 1, 0.01);
    const auto held_out = synthetic_plans(30, 2, 0.01);
    DppTraining t = train_dpp(train, kSmall, small_config());
    REQUIRE(t.finished);
    CHECK(t.validation_sequences == 24);
    const double nll = dpp_nll(t.model, held_out);
    INFO("held-out NLL " << nll);
    // A perfect predictor with this noise reaches ≈ −3.2 (normalised units) on a stroke and ≈ −1.6
    // on a gesture's first stroke, where only θ counts (its Δt is unused): ≈ −2.9 in all. Predicting
    // only the marginal distribution gives ≈ +1.7. The bound asks for most of the structure.
    CHECK(nll < -2.3);
    double err_dt = 0, err_theta = 0;
    int n = 0;
    for (const Plan& p : held_out) {
        PredictOptions o;
        o.most_likely = true;
        const Plan pred = predict_dynamics(t.model, p, o);
        for (const Gesture& g : pred.gestures)
            for (std::size_t i = 0; i < g.strokes.size(); ++i) {
                const Vec2 dv = g.targets[i + 1] - g.targets[i];
                err_dt += std::abs(g.strokes[i].dt - true_dt(dv));
                err_theta += std::abs(g.strokes[i].theta - true_theta(dv));
                ++n;
            }
    }
    INFO("mean |Δt error| " << err_dt / n << ", mean |θ error| " << err_theta / n);
    CHECK(err_dt / n < 0.015);     // Δt spans 0.3…0.6
    CHECK(err_theta / n < 0.03);   // θ spans −0.6…0.6
}

TEST_CASE("training and sampling are deterministic per seed", "[rmdn][train][determinism]") {
    const auto plans = synthetic_plans(40, 7, 0.05);
    TrainConfig c = small_config();
    c.epochs = 3;
    c.keep = 0.9;
    DppTraining a = train_dpp(plans, kSmall, c);
    DppTraining b = train_dpp(plans, kSmall, c);
    REQUIRE(a.model.net.params().size() == b.model.net.params().size());
    CHECK(std::memcmp(a.model.net.params().data(), b.model.net.params().data(), a.model.net.params().size() * sizeof(float)) == 0);
    // Data-parallel training (two and three threads over fixed shards) gives the same model bit for
    // bit; batch 40 makes three shards, the last one short.
    {
        TrainConfig p = c;
        p.batch = 40;
        DppTraining one = train_dpp(plans, kSmall, p);
        p.threads = 2;
        DppTraining two = train_dpp(plans, kSmall, p);
        p.threads = 3;
        DppTraining three = train_dpp(plans, kSmall, p);
        const std::size_t bytes = one.model.net.params().size() * sizeof(float);
        CHECK(std::memcmp(one.model.net.params().data(), two.model.net.params().data(), bytes) == 0);
        CHECK(std::memcmp(one.model.net.params().data(), three.model.net.params().data(), bytes) == 0);
        CHECK(one.model.training["best_validation_nll"] == three.model.training["best_validation_nll"]);
    }
    c.seed = 5;
    DppTraining other = train_dpp(plans, kSmall, c);
    CHECK(std::memcmp(a.model.net.params().data(), other.model.net.params().data(), a.model.net.params().size() * sizeof(float)) != 0);

    PredictOptions o;
    o.seed = 42;
    const Plan p1 = predict_dynamics(a.model, plans[0], o);
    const Plan p2 = predict_dynamics(a.model, plans[0], o);
    CHECK(p1 == p2);
    o.seed = 43;
    CHECK(predict_dynamics(a.model, plans[0], o) != p1);
    o.prime = &plans[1];
    const Plan primed = predict_dynamics(a.model, plans[0], o);
    CHECK(primed == predict_dynamics(a.model, plans[0], o));
    CHECK(primed != predict_dynamics(a.model, plans[0], PredictOptions{43, 0.0, nullptr, false}));
    // Bias makes samples tidier: the spread over seeds shrinks.
    auto spread = [&](double bias) {
        double var = 0.0;
        const std::size_t m = plans[0].gestures[0].strokes.size();
        for (std::size_t i = 0; i < m; ++i) {
            double s = 0, s2 = 0;
            for (std::uint64_t seed = 1; seed <= 16; ++seed) {
                const double th = predict_dynamics(a.model, plans[0], PredictOptions{seed, bias, nullptr, false}).gestures[0].strokes[i].theta;
                s += th;
                s2 += th * th;
            }
            var += s2 / 16 - (s / 16) * (s / 16);
        }
        return var;
    };
    const double loose = spread(0.0), tidy = spread(3.0);
    INFO("θ variance over seeds: bias 0 → " << loose << ", bias 3 → " << tidy);
    CHECK(tidy < 0.5 * loose);
}

TEST_CASE("a fresh training tries initialisations and goes on with the best by validation NLL", "[rmdn][train]") {
    const auto plans = synthetic_plans(40, 11, 0.05);
    TrainConfig c = small_config();
    c.epochs = 20;
    c.keep = 0.9;
    c.initialisations = 3;
    REQUIRE(c.trial_epochs() == 2);
    const DppTraining tried = train_dpp(plans, kSmall, c);
    const auto& t = tried.model.training;
    CHECK(t["initialisations"] == 3);
    CHECK(t["trial_epochs"] == 2);
    REQUIRE(t["trial_validation_nll"].size() == 3);
    std::vector<double> trial;
    for (const auto& v : t["trial_validation_nll"]) trial.push_back(v.get<double>());
    const int chosen = t["initialisation"].get<int>();
    CHECK(trial[static_cast<std::size_t>(chosen)] == *std::min_element(trial.begin(), trial.end()));
    // The seed's own initialisation, trained alone for the trial's epochs, is the first trial.
    TrainConfig alone = c;
    alone.initialisations = 1;
    alone.epochs = 2;
    const DppTraining first = train_dpp(plans, kSmall, alone);
    CHECK(first.model.training["best_validation_nll"].get<double>() == trial[0]);
    // Going on with the chosen one only improves on its trial.
    CHECK(t["best_validation_nll"].get<double>() <= trial[static_cast<std::size_t>(chosen)]);
    // One initialisation is the seed's own, with nothing tried.
    alone.epochs = c.epochs;
    const DppTraining single = train_dpp(plans, kSmall, alone);
    CHECK(single.model.training["initialisations"] == 1);
    CHECK_FALSE(single.model.training.contains("trial_validation_nll"));
}

TEST_CASE("an interrupted training resumed from its checkpoint equals an uninterrupted one", "[rmdn][train][checkpoint]") {
    const auto plans = synthetic_plans(40, 9, 0.05);
    TrainConfig c = small_config();
    c.epochs = 6;
    c.keep = 0.9;
    const DppTraining full = train_dpp(plans, kSmall, c);
    std::atomic<bool> stop{false};
    DppTraining part = train_dpp(plans, kSmall, c, [&](const EpochReport& r) {
        if (r.fraction == 1.0 && r.epoch == 3) stop = true;
    }, &stop);
    REQUIRE_FALSE(part.finished);
    REQUIRE(part.model.checkpoint);
    CHECK(part.model.checkpoint->epoch == 3);
    const Model cp = parse_model(serialise_model(part.model), "cp.dpp");
    REQUIRE(cp.checkpoint);
    const DppTraining resumed = train_dpp(plans, kSmall, c, {}, nullptr, &cp);
    REQUIRE(resumed.finished);
    CHECK(std::memcmp(full.model.net.params().data(), resumed.model.net.params().data(), full.model.net.params().size() * sizeof(float)) == 0);
}

TEST_CASE("model files round-trip and damaged ones give precise errors", "[rmdn][model]") {
    const auto plans = synthetic_plans(10, 3, 0.05);
    TrainConfig c = small_config();
    c.epochs = 1;
    const DppTraining t = train_dpp(plans, kSmall, c);
    const std::string bytes = serialise_model(t.model);
    const Model back = parse_model(bytes, "style.dpp");
    CHECK(back.shape == t.model.shape);
    CHECK(back.data_digest == t.model.data_digest);
    CHECK(back.norm.mean == t.model.norm.mean);
    CHECK(std::memcmp(back.net.params().data(), t.model.net.params().data(), back.net.params().size() * sizeof(float)) == 0);
    CHECK(serialise_model(back) == bytes);

    auto error_of = [](const std::string& b) -> std::string {
        try {
            (void)parse_model(b, "style.dpp");
        } catch (const InputError& e) {
            return e.what();
        }
        return "no error";
    };
    CHECK_THAT(error_of("hello"), Contains("style.dpp") && Contains("not a ductus RMDN model"));
    CHECK_THAT(error_of(bytes.substr(0, 12)), Contains("truncated at byte 12"));
    CHECK_THAT(error_of(bytes.substr(0, 100)), Contains("truncated at byte 100"));
    CHECK_THAT(error_of(bytes.substr(0, bytes.size() - 1)),
               Contains("truncated at byte " + std::to_string(bytes.size() - 1)) && Contains(std::to_string(bytes.size()) + " bytes"));
    CHECK_THAT(error_of(bytes + "x"), Contains("unexpected bytes"));
    std::string flipped = bytes;
    flipped[bytes.size() - 100] ^= 0x10;
    CHECK_THAT(error_of(flipped), Contains("checksum mismatch"));
    std::string v2 = bytes;
    v2[8] = 2;
    CHECK_THAT(error_of(v2), Contains("unsupported version 2") && Contains("version 1"));
    // A consistent file (valid checksum) whose block list disagrees with its architecture.
    std::uint32_t hl;
    std::memcpy(&hl, bytes.data() + 12, 4);
    std::string header = bytes.substr(16, hl);
    const auto at = header.find("\"cols\": 64");  // lstm1.W is 128 × (32 + 32)
    REQUIRE(at != std::string::npos);
    header.replace(at, 10, "\"cols\": 65");
    std::string bad = bytes.substr(0, 16) + header + bytes.substr(16 + hl, bytes.size() - 16 - hl - 8);
    const std::uint64_t sum = fnv1a64(bad);
    bad.append(reinterpret_cast<const char*>(&sum), 8);
    CHECK_THAT(error_of(bad), Contains("shape of layer 1") && Contains("128×65") && Contains("128×64"));
}
