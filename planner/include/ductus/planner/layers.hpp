#pragma once
// Layers of a drawing as plotter users make them: Inkscape layers (vpype writes them too) named by
// AxiDraw's layer-control conventions, or groups of one stroke colour. A layer is what one pen
// draws; selecting layers keeps them at their place on the page.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ductus {

struct Trace;

/// One layer: its name as written and what AxiDraw's conventions read from it.
///   "3 outline"   layer number 3 (a leading integer 0…1000)
///   "!2 red"      pause before the layer (the first non-blank character is '!')
///   "% notes"     documentation layer: never plotted
///   "1+H40+S25+D500 x"  pen-down height 40 %, pen-down speed 25 %, 500 ms delay before the layer
struct LayerInfo {
    std::string name;                        ///< the label as written ("" for strokes outside any layer)
    std::string id;                          ///< the SVG id of the layer's group, if any
    std::optional<int> number;               ///< AxiDraw layer number
    bool pause_before = false;               ///< '!': stop for the user before this layer
    bool documentation = false;              ///< '%': not plotted (the reader keeps no strokes for it)
    std::optional<double> pen_down_percent;  ///< +H: pen-down height, 0…100 %
    std::optional<double> speed_percent;     ///< +S: pen-down speed, 1…100 % of the machine's
    std::optional<double> delay_s;           ///< +D: wait before the layer, seconds
    std::string colour;                      ///< stroke colour of its first stroke, "#rrggbb" ("" when none)
    double stroke_width_mm = 0.0;            ///< stroke width of its first stroke (0 when unknown)
    std::size_t colours = 0;                 ///< distinct stroke colours among its strokes
    friend bool operator==(const LayerInfo&, const LayerInfo&) = default;
};

/// Reads AxiDraw's layer-control codes from a layer name (case-insensitive codes, blanks before
/// them ignored, the last of a kind wins; out-of-range values are ignored, as AxiDraw does).
LayerInfo parse_layer_name(std::string_view name);

/// How strokes become layers when a drawing is read.
enum class GroupBy {
    layer,   ///< Inkscape layers (content outside every layer is a layer of its own)
    colour,  ///< one layer per stroke colour, in order of first appearance
    none,    ///< one layer for everything
};
GroupBy parse_group_by(std::string_view s);  ///< layer | colour (color) | none; InputError otherwise

enum class LayerOrder {
    document,  ///< as in the file
    number,    ///< by AxiDraw layer number, ascending; unnumbered layers after, in file order
};
LayerOrder parse_layer_order(std::string_view s);  ///< document | number; InputError otherwise

/// "#rrggbb" for an SVG colour (named, #rgb, #rrggbb, rgb(…)); nullopt when it is no colour.
std::optional<std::string> normalise_colour(std::string_view css);
/// A name for a "#rrggbb" colour: the CSS keyword when there is one ("red", "cyan"), else the hex.
std::string colour_name(std::string_view hex);

/// The layer's name for messages: its label, else its colour, else "(no layer)".
std::string display_name(const LayerInfo& layer);

/// Keeps the layers `wanted` names (a number matches the layer number, anything else the name,
/// case-insensitively), in `order`; strokes keep their coordinates (nothing is re-fitted).
/// Documentation layers and layers without strokes are dropped. InputError naming the layers
/// there are when a wanted layer matches none.
Trace select_layers(const Trace& trace, const std::vector<std::string>& wanted, LayerOrder order, std::string_view source);

/// The strokes of each layer in turn (one trace per layer with strokes, in the trace's layer
/// order, each with that single layer as layers[0] and every stroke's layer = 0; page and
/// warnings stay with the first).
std::vector<Trace> split_layers(const Trace& trace);
/// The same, moving the strokes out of `trace` (a big drawing is not held twice).
std::vector<Trace> split_layers(Trace&& trace);

}  // namespace ductus
