// Evaluation stages: score a pipeline's output against the simulator's ground truth.
#include "combmap/plugin.hpp"
#include "detection_eval.hpp"
#include "map_eval.hpp"

COMBMAP_PLUGIN("eval", "1.0", COMBMAP_STAGE(combmap::eval_stages::DetectionEval),
               COMBMAP_STAGE(combmap::eval_stages::MapEval));
