// The cell content classifier plugin (docs/method.md §4.6).
#include "combmap/plugin.hpp"
#include "truth_stage.hpp"
#include "xresnet_stage.hpp"

COMBMAP_PLUGIN("classify", "1.0", COMBMAP_STAGE(combmap::classify::XResNetClassifier),
               COMBMAP_STAGE(combmap::classify::TrueClassClassifier));
