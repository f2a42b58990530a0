// Forwards to raster/raster.hpp, where the rasteriser lives (below media/ and metrics/). Kept for
// includes that still name it here; new code includes raster/raster.hpp.
#pragma once

#include "raster/raster.hpp"
