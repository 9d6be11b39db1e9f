#pragma once
// The viewer's names for the one table of class colours (framework/include/combmap/class_colours.hpp),
// which the pictures, the RViz markers and the colony-count plots share.

#include "combmap/class_colours.hpp"

namespace combmap::viewer {

using combmap::ClassColour;
using combmap::ClassColourBgr;
using combmap::IsLight;
using combmap::kClassColours;
using combmap::Rgb;

}  // namespace combmap::viewer
