#pragma once
// completeness.png: the figures of every view as curves (views on x, 0-100 %
// on y): the ground-truth completeness at 5 mm overall (thick) and per POI,
// at 2 cm overall, and the paper's completeness overall.

#include <string>
#include <vector>

#include "frontel/eval/evaluator.h"

namespace frontel::eval {

/// Writes the plot as a PNG; throws std::runtime_error if it cannot.
void PlotCompleteness(const std::vector<ViewRecord>& records, const std::string& file);

}  // namespace frontel::eval
