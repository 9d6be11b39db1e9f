// Fuzz target: any bytes as a pipeline file. Parsing reports problems as diagnostics; nothing may
// throw, crash, leak or hang.
#include <cstddef>
#include <cstdint>
#include <string>

#include "combmap/pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  combmap::Diagnostics d;
  const combmap::PipelineSpec spec = combmap::ParsePipelineText(text, "fuzz.yaml", &d);
  (void)d.ToString();
  // The override syntax goes through the same YAML reading.
  if (!spec.nodes.empty() && size > 0) {
    combmap::PipelineSpec copy = spec;
    combmap::ApplyOverride(&copy, spec.nodes.front().id + ".p=" + text.substr(0, 64), &d);
  }
  return 0;
}
