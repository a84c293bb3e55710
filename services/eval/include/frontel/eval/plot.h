#pragma once
// The share-over-views charts (ShareChart), and completeness.png: the figures of every view as curves (views on x, 0-100 %
// on y): the ground-truth completeness at 5 mm overall (thick) and per POI,
// at 2 cm overall, and the paper's completeness overall.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "frontel/eval/evaluator.h"

namespace frontel::eval {

/// A chart of shares over views, what completeness.png and nbv.png are
/// drawn on: 0-100 % on y with a grid line every 10 %, views 0..views on x,
/// a title, and a legend column on the right.
class ShareChart {
 public:
  ShareChart(int width, int height, int legend_width, int views, const std::string& title);
  /// The pixel of a share at a view.
  cv::Point At(double view, double share) const;
  /// The legend's index-th entry: a line of the curve's colour and its label.
  void Key(int index, const std::string& label, const cv::Scalar& colour, int thickness);
  cv::Mat& image() { return image_; }
  /// Writes the PNG; throws std::runtime_error if it cannot.
  void Write(const std::string& file) const;

 private:
  static constexpr int kLeft = 60, kTop = 30, kBottom = 50;
  cv::Mat image_;
  int legend_width_, views_;
};

/// Writes the plot as a PNG; throws std::runtime_error if it cannot.
void PlotCompleteness(const std::vector<ViewRecord>& records, const std::string& file);

}  // namespace frontel::eval
