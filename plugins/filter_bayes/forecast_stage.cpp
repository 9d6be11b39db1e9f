#include "forecast_stage.hpp"

#include <fmt/format.h>

#include <map>
#include <stdexcept>


namespace combmap::filter_bayes {

CombMap ForecastMap(const filter::CellFilter& filter, CombMap map, int days) {
  const auto names = filter::state_names(filter.model().states());
  if (!map.state_names.empty() && map.state_names != names)
    throw std::runtime_error(fmt::format(
        "filter_bayes.forecast: the map's {} states are not the filter's {} (give the filter the map's stage durations)",
        map.state_names.size(), names.size()));
  map.state_names = names;
  const double target = map.time_days + days;
  // Cells grouped by how many prediction steps they need, so that each group is one batch.
  std::map<int, std::vector<std::size_t>> by_steps;
  for (std::size_t i = 0; i < map.cells.size(); ++i) {
    Cell& c = map.cells[i];
    if (c.belief.state_probabilities.size() == 0) {
      c.belief = filter.InitialBelief(c.last_observed_days);
    } else if (c.belief.state_probabilities.size() != filter.num_states()) {
      throw std::runtime_error(fmt::format("filter_bayes.forecast: cell {} has a belief over {} states, the filter has {}",
                                           c.id, c.belief.state_probabilities.size(), filter.num_states()));
    }
    by_steps[filter::CellFilter::PredictionDays(c.belief, target)].push_back(i);
  }
  for (const auto& [steps, cells] : by_steps) {
    std::vector<Belief> beliefs;
    beliefs.reserve(cells.size());
    for (std::size_t i : cells) beliefs.push_back(std::move(map.cells[i].belief));
    if (steps > 0) filter.PredictBatch(beliefs, steps);
    for (std::size_t k = 0; k < cells.size(); ++k) {
      Cell& c = map.cells[cells[k]];
      c.belief = std::move(beliefs[k]);
      c.summary = filter.Summarize(c.belief);
      c.class_probabilities = filter.ClassProbabilities(c.belief);
    }
  }
  map.time_days = target;
  return map;
}

StageInfo Forecast::Info() {
  return {.name = "filter_bayes.forecast",
          .summary = "every cell's belief predicted forecast_days past the map's time (prediction only)",
          .yaml_example = "id: forecast\n"
                          "stage: filter_bayes.forecast\n"
                          "inputs: {map: map/map}\n"
                          "params: {forecast_days: 5, confusion_matrix_path: cell_classifier_confusion.csv}",
          .inputs = {kMapIn},
          .outputs = {kMapOut}};
}

Forecast::Forecast(const Options& options, const StageContext& context)
    : options_(options), filter_(filter::WithResolvedFiles(options.filter, context)) {}

void Forecast::Process(const Inputs& in, Outputs& out) {
  out.Emit(kMapOut, ForecastMap(filter_, *in.Get(kMapIn), options_.forecast_days));
}

}  // namespace combmap::filter_bayes
