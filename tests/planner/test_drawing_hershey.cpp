#include <catch2/catch.hpp>

#include <string>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/hershey.hpp"

using namespace ductus;
using Catch::Matchers::Contains;

TEST_CASE("every installed Hershey font parses", "[drawing][hershey]") {
    const auto names = hershey_font_names();
    REQUIRE(names.size() >= 30);  // Debian's hershey-fonts-data ships 32
    CHECK(std::find(names.begin(), names.end(), "futural") != names.end());
    CHECK(std::find(names.begin(), names.end(), "scripts") != names.end());
    for (const std::string& name : names) {
        CAPTURE(name);
        const HersheyFont font = load_hershey_font(name);
        CHECK(font.name == name);
        CHECK(font.glyphs.size() >= 95);  // printable ASCII at least
        CHECK(font.cap_height() > 0.0);
        std::size_t with_ink = 0, negative_advance = 0, out_of_box = 0;
        for (const HersheyGlyph& g : font.glyphs) {
            if (g.advance() < 0) ++negative_advance;
            if (!g.strokes.empty()) ++with_ink;
            for (const auto& s : g.strokes)
                for (Vec2 v : s)
                    if (std::abs(v.x) > 50 || std::abs(v.y) > 50) ++out_of_box;
        }
        CHECK(negative_advance == 0);
        CHECK(out_of_box == 0);
        CHECK(with_ink >= 30);  // symbol fonts (markers) fill only part of the table
        // Every printable ASCII character lays out.
        std::string all;
        for (char c = 33; c < 127; ++c) all += c;
        CHECK(!hershey_text(all, font, {}).empty());
    }
    for (const char* name : {"futural", "scripts"}) {
        const HersheyFont font = load_hershey_font(name);
        CHECK(font.glyph(U' ')->strokes.empty());
        CHECK(font.glyph(U' ')->advance() > 0);
        CHECK(font.cap_height() == 21.0);
        for (char32_t c = 33; c < 127; ++c) CHECK(!font.glyph(c)->strokes.empty());
    }
}

TEST_CASE("\"Hello\" in futural: strokes, bearings and size", "[drawing][hershey]") {
    HersheyOptions opt;
    opt.size_mm = 21.0;  // futural's H spans 21 units (−12…9): 1 unit = 1 mm
    const Trace t = hershey_text("Hello", opt);
    CHECK(t.strokes.size() == 7);  // H: 3, e l l o: 1 each
    const auto b = trace_bounds(t);
    // H's left stem is 4 units right of its left bearing; o's right edge: advances 22+18+8+8, then 16.
    CHECK(b->min.x == Approx(4.0));
    CHECK(b->max.x == Approx(72.0));
    CHECK(b->min.y == Approx(0.0));   // the baseline (o and e reach it)
    CHECK(b->max.y == Approx(21.0));  // cap height (H and l top)
    // The H's crossbar: from (4, 9) to (18, 9) above the baseline... 9 − (−2) = 11 mm up.
    CHECK(t.strokes[2].points[0].position.x == Approx(4.0));
    CHECK(t.strokes[2].points[0].position.y == Approx(11.0));

    opt.size_mm = 10.5;
    const auto half = trace_bounds(hershey_text("Hello", opt));
    CHECK(half->max.x == Approx(36.0));
    CHECK(half->max.y == Approx(10.5));

    opt.letter_spacing_mm = 1.0;  // added after each character
    CHECK(trace_bounds(hershey_text("Hello", opt))->max.x == Approx(36.0 + 4.0));
}

TEST_CASE("Hershey text: line breaks, unknown characters, empty text", "[drawing][hershey][errors]") {
    HersheyOptions opt;
    opt.size_mm = 10.0;
    opt.line_spacing = 2.0;
    const Trace two = hershey_text("l\r\nl", opt);
    REQUIRE(two.strokes.size() == 2);
    CHECK(two.strokes[1].points[0].position.x == Approx(two.strokes[0].points[0].position.x));
    CHECK(two.strokes[0].points[0].position.y - two.strokes[1].points[0].position.y == Approx(20.0));
    CHECK_THROWS_WITH(hershey_text("Grüße", opt), Contains("U+00FC") && Contains("byte 2") && Contains("futural"));
    CHECK_THROWS_WITH(hershey_text("a\tb", opt), Contains("U+0009"));
    CHECK_THROWS_WITH(hershey_text("", opt), Contains("empty"));
    CHECK_THROWS_WITH(hershey_text("   \n ", opt), Contains("nothing to draw"));
    CHECK_THROWS_WITH(hershey_text("\xff", opt), Contains("UTF-8"));
    opt.font = "nosuchfont";
    CHECK_THROWS_WITH(hershey_text("a", opt), Contains("nosuchfont") && Contains("futural"));
    opt.font = "futural";
    opt.size_mm = 0;
    CHECK_THROWS_AS(hershey_text("a", opt), InputError);
}

TEST_CASE("Hershey entries may wrap over lines, malformed entries are named", "[drawing][hershey][errors]") {
    // Two glyphs (space, '!'); the second wrapped after its third pair.
    const std::string font = "12345  1JZ\n"
                             "12345  9MWRFRT RRYQ\nZR[SZRY\n";
    const HersheyFont f = parse_hershey_font(font, "w.jhf");
    REQUIRE(f.glyphs.size() == 2);
    const HersheyGlyph& bang = f.glyphs[1];
    CHECK(bang.left == -5);
    CHECK(bang.right == 5);
    REQUIRE(bang.strokes.size() == 2);
    CHECK(bang.strokes[0].size() == 2);
    CHECK(bang.strokes[1].size() == 5);
    CHECK(bang.strokes[1][1] == Vec2{-1, 8});  // 'Q' − 'R', 'Z' − 'R' across the break
    CHECK_THROWS_WITH(parse_hershey_font("12345  9MWRFRT\n", "t.jhf"), Contains("t.jhf") && Contains("ends after"));
    CHECK_THROWS_WITH(parse_hershey_font("12345  xMW\n", "t.jhf"), Contains("line 1, column 8") && Contains("pair count"));
    CHECK_THROWS_WITH(parse_hershey_font("12345  1JZ\n1234", "t.jhf"), Contains("line 2") && Contains("truncated"));
    CHECK_THROWS_WITH(parse_hershey_font("12345  1JZQQ\n", "t.jhf"), Contains("line 1, column 11") && Contains("after 1 pairs"));
    CHECK_THROWS_WITH(parse_hershey_font("", "t.jhf"), Contains("no glyphs"));
}
