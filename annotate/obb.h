// Oriented bounding boxes from masks or projected points, and YOLO-OBB label lines as
// Ultralytics reads them: `class x1 y1 x2 y2 x3 y3 x4 y4`, corners normalised by the image width
// and height and clipped to [0, 1].
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/image.h"
#include "core/oriented_box.h"

namespace cad2skill::annotate {

// Minimum-area enclosing rectangle of a point set (convex hull, then rotating calipers).
// Throws Error for an empty set. Degenerate sets give a zero-width or zero-height box.
OrientedBox MinAreaRect(const std::vector<Eigen::Vector2d>& points);

// Minimum-area rectangle around the set pixels of a mask (value > 0), in the pixel-corner
// convention: the corners of the set pixels are enclosed. nullopt for an empty mask.
std::optional<OrientedBox> MaskOrientedBox(const Image<std::uint8_t>& mask);
// The same for the pixels equal to `id` in an id image.
std::optional<OrientedBox> IdOrientedBox(const Image<std::uint16_t>& ids, std::uint16_t id);
// IdOrientedBox of every id 1..max_id in one pass over the image (element id - 1; ids above
// max_id are ignored): the same boxes as one call per id.
std::vector<std::optional<OrientedBox>> IdOrientedBoxes(const Image<std::uint16_t>& ids,
                                                        std::uint16_t max_id);

// One label line. Corners are divided by width and height and clipped to [0, 1].
std::string YoloObbLine(int class_id, const OrientedBox& box, int image_width, int image_height);

struct YoloObbLabel {
  int class_id = 0;
  std::array<Eigen::Vector2d, 4> corners;  // normalised
};
// Parses one line; throws Error naming `where` (file:line) and the problem.
YoloObbLabel ParseYoloObbLine(const std::string& line, const std::string& where);

}  // namespace cad2skill::annotate
