#pragma once
// The RMDN model file (docs/rmdn.md): magic "DUCTRMDN", version, a JSON header (architecture,
// normalisation statistics, training configuration, digest of the training data, array list),
// fp32 arrays (weights; for checkpoints also Adam's moments and the best weights), and an
// FNV-1a 64 checksum over everything before it. Loading says precisely what is wrong.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "ductus/planner/rmdn.hpp"
#include "ductus/planner/rmdn_train.hpp"

namespace ductus::rmdn {

inline constexpr std::string_view kModelMagic = "DUCTRMDN";
inline constexpr std::uint32_t kModelVersion = 1;

/// The VTP's style code (rmdn_vtp.hpp, style_features): what each input after [Δv, u] measures,
/// in this order. A model file names them; one that lists others is refused.
inline constexpr std::array<std::string_view, 6> kStyleFeatureNames{"axis_cos", "axis_sin", "slant", "log_step", "turn", "pen_up_rate"};

/// Input and target statistics: x' = (x − mean) / scale per input column (the pen-up flag has
/// mean 0 and scale 1); targets (Δt, θ) use the statistics of columns 3 and 4.
struct Normalisation {
    std::array<double, 5> mean{0, 0, 0, 0, 0};
    std::array<double, 5> scale{1, 1, 1, 1, 1};
    double dt_min = 0.0, dt_max = 1.0;         ///< range of Δt in the training data
    double theta_min = -1.0, theta_max = 1.0;  ///< range of θ in the training data
    /// VTP with a style code (Shape::style > 0): mean and standard deviation of each style feature
    /// (style_features, rmdn_vtp.hpp) over the training chains' codes; empty otherwise.
    std::vector<double> style_mean, style_scale;
    /// VTP: the longest pen-down |Δv| in the training data (diagonals; 0 in files written before it).
    /// A sampled step longer than that is a jump, drawn with the pen up (sample_points).
    double pen_down_step_max = 0.0;
};

struct Model {
    std::string kind = "dpp";  ///< "dpp" (dynamics, rmdn_dpp.hpp) or "vtp" (targets, rmdn_vtp.hpp)
    Shape shape;
    Normalisation norm;
    nlohmann::json training = nlohmann::json::object();  ///< configuration and results, for people
    std::string data_digest;                             ///< "fnv1a64:<16 hex digits>"
    Network<float> net{shape};
    std::optional<TrainerState> checkpoint;  ///< present in checkpoint files (for --resume)
};

/// 64-bit FNV-1a of `bytes`, continuing from `state`.
std::uint64_t fnv1a64(std::string_view bytes, std::uint64_t state = 0xcbf29ce484222325ULL);

std::string serialise_model(const Model& model);
/// InputError naming `source` and what is wrong: not a model file, unsupported version, truncated at
/// byte N, checksum mismatch, header field, shape of layer k, and — when `expected_kind` is given —
/// a model of the other kind ("dpp" or "vtp").
Model parse_model(std::string_view bytes, std::string_view source, std::string_view expected_kind = {});

}  // namespace ductus::rmdn
