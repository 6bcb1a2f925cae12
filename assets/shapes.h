// Procedural CAD-like parts: extrusions of random polygons, boxes, cylinders, rings, stars, L-,
// T- and U-profiles, plates with holes, gears, frustums, and large trays, bins and blocks. Two
// disjoint sets of families: one to pretrain the detector on (none of them the paper's six
// objects) and one held out of it, to measure how pretrained weights transfer to parts neither
// the pretraining nor the paper saw.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/mesh.h"
#include "core/rng.h"

namespace cad2skill::assets {

enum class ShapeSet { kPretrain, kTransfer };

// The family names of a set, in a fixed order.
const std::vector<std::string>& ShapeFamilies(ShapeSet set);

// Parses "pretrain" or "transfer"; throws UsageError naming the value otherwise.
ShapeSet ParseShapeSet(std::string_view name);

// Whether `family` makes large parts: open trays and bins and blocks of 80-320 mm, the size of
// the containers that small parts are picked from and placed into (scenes hold fewer of them).
bool IsLargeFamily(std::string_view family);

// One random part of `family` (any set's), in millimetres, bottom at z = 0: a closed, outward
// wound mesh of 5-90 mm (80-320 mm for a large family). Throws Error for an unknown family.
Mesh MakeShape(std::string_view family, Rng& rng);

}  // namespace cad2skill::assets
