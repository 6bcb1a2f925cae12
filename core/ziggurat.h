// A standard normal draw that costs about one uniform: Marsaglia and Tsang's ziggurat (128
// layers, one 64-bit draw for both the layer and the position in it; the tail beyond r by
// Marsaglia's exponential method), for the per-pixel noise of whole images where Rng::Normal's
// logarithm and cosine per value dominate. Exactly normal; a stream of its own (its draws per
// value vary: one about 98.8% of the time), so it is not a drop-in for Rng::Normal's bytes.
#pragma once

#include "core/rng.h"

namespace cad2skill {

double ZigguratNormal(Rng& rng);

}  // namespace cad2skill
