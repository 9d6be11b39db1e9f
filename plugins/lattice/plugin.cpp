// The lattice plugin: completes a tile's cells along the comb's hexagonal lattice (issue 14).
#include "combmap/plugin.hpp"
#include "lattice_completion.hpp"

COMBMAP_PLUGIN("lattice", "1.0", COMBMAP_STAGE(combmap::lattice::LatticeCompletion));
