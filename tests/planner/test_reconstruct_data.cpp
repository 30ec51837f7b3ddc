// Reconstruction of the vendored real drawings and of Hershey glyphs: median SNR_t per data set.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/hershey.hpp"
#include "ductus/planner/reconstruct.hpp"

using namespace ductus;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const fs::path kData = DUCTUS_SHARED_DATA_DIR;

double quantile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

std::vector<fs::path> drawings_in(const fs::path& dir) {
    std::vector<fs::path> out;
    for (const auto& e : fs::directory_iterator(dir)) {
        const std::string ext = e.path().extension().string();
        if (ext == ".gml" || ext == ".json") out.push_back(e.path());
    }
    std::sort(out.begin(), out.end());
    return out;
}

void report(const char* name, const std::vector<double>& snr) {
    std::printf("[reconstruct] %-20s %4zu items: SNR_t median %.1f dB, p5 %.1f dB, min %.1f dB\n", name, snr.size(),
                quantile(snr, 0.5), quantile(snr, 0.05), quantile(snr, 0.0));
}

/// Reconstructs every drawing of a folder; returns the SNRs of those that have strokes.
std::vector<double> reconstruct_folder(const fs::path& dir, std::size_t& empty) {
    std::vector<double> snr;
    for (const fs::path& file : drawings_in(dir)) {
        INFO(file.string());
        Trace trace;
        try {
            trace = read_drawing_file(file.string());
        } catch (const InputError& e) {
            // Only the deliberately empty tag may fail, and it must say why.
            CHECK_THAT(std::string(e.what()), Contains("no strokes"));
            ++empty;
            continue;
        }
        const ReconstructionResult r = reconstruct(trace);
        REQUIRE(r.plan.gestures.size() == trace.strokes.size());
        REQUIRE_NOTHROW(validate(r.plan));
        CHECK(std::isfinite(r.snr_t_db));
        snr.push_back(r.snr_t_db);
    }
    return snr;
}

}  // namespace

TEST_CASE("every GML tag reconstructs, median SNR_t >= 20 dB, the empty tag says so", "[reconstruct][data]") {
    std::size_t empty = 0;
    const auto snr = reconstruct_folder(kData / "gml", empty);
    CHECK(empty == 1);
    REQUIRE(snr.size() >= 30);
    report("gml", snr);
    CHECK(quantile(snr, 0.5) >= 20.0);
    // Through the reconstruction API too: an empty trace is a clear error, not a crash.
    CHECK_THROWS_WITH(reconstruct(Trace{}), Contains("no pen-down strokes"));
}

TEST_CASE("every handwritten letter reconstructs, median SNR_t >= 20 dB per writer", "[reconstruct][data]") {
    for (const char* writer : {"jules", "max"}) {
        std::size_t empty = 0;
        const auto snr = reconstruct_folder(kData / "handwriting" / writer, empty);
        CHECK(empty == 0);
        CHECK(snr.size() == 26);
        report((std::string("handwriting/") + writer).c_str(), snr);
        CHECK(quantile(snr, 0.5) >= 20.0);
    }
}

TEST_CASE("every printable glyph of futural and scripts: median SNR_t >= 20 dB", "[reconstruct][data][hershey]") {
    for (const char* name : {"futural", "scripts"}) {
        const HersheyFont font = load_hershey_font(name);
        HersheyOptions layout;
        layout.font = name;
        std::vector<double> snr;
        for (char32_t c = 33; c < 127; ++c) {
            const HersheyGlyph* glyph = font.glyph(c);
            REQUIRE(glyph != nullptr);
            if (glyph->strokes.empty()) continue;
            const Trace trace = hershey_text(std::string(1, static_cast<char>(c)), font, layout);
            const ReconstructionResult r = reconstruct(trace);
            REQUIRE(r.plan.gestures.size() == trace.strokes.size());
            snr.push_back(r.snr_t_db);
        }
        CHECK(snr.size() == 94);
        report(name, snr);
        CHECK(quantile(snr, 0.5) >= 20.0);
    }
}
