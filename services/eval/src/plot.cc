#include "frontel/eval/plot.h"

#include <algorithm>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace frontel::eval {

ShareChart::ShareChart(int width, int height, int legend_width, int views, const std::string& title)
    : image_(height, width, CV_8UC3, cv::Scalar(255, 255, 255)), legend_width_(legend_width), views_(std::max(1, views)) {
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
  for (int k = 0; k <= 10; ++k) {  // grid every 10 %
    const cv::Point a = At(0, k / 10.0), b = At(views_, k / 10.0);
    cv::line(image_, a, b, k == 0 ? black : grey);
    if (k % 2 == 0)
      cv::putText(image_, std::to_string(k * 10) + "%", {8, a.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black);
  }
  cv::line(image_, At(0, 0), At(0, 1), black);
  for (int v = 0; v <= views_; ++v) {
    const cv::Point a = At(v, 0);
    cv::putText(image_, std::to_string(v), {a.x - 4, height - kBottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black);
  }
  cv::putText(image_, "views after POI_INIT", {kLeft + (width - kLeft - legend_width) / 2 - 95, height - 12},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, black);
  cv::putText(image_, title, {kLeft, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black);
}

cv::Point ShareChart::At(double view, double share) const {
  return cv::Point(kLeft + static_cast<int>((image_.cols - kLeft - legend_width_) * view / views_),
                   image_.rows - kBottom - static_cast<int>((image_.rows - kTop - kBottom) * share));
}

void ShareChart::Key(int index, const std::string& label, const cv::Scalar& colour, int thickness) {
  const cv::Point key(image_.cols - legend_width_ + 15, kTop + 20 + 20 * index);
  cv::line(image_, key, key + cv::Point(20, 0), colour, std::max(2, thickness), cv::LINE_AA);
  cv::putText(image_, label, key + cv::Point(26, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
}

void ShareChart::Write(const std::string& file) const {
  if (!cv::imwrite(file, image_)) throw std::runtime_error("cannot write " + file);
}

void PlotCompleteness(const std::vector<ViewRecord>& records, const std::string& file) {
  const int views = records.empty() ? 1 : records.back().iteration;
  ShareChart chart(720, 440, 190, views, "completeness per view (frontel-eval)");
  cv::Mat& img = chart.image();

  struct Curve {
    std::string label;
    cv::Scalar colour;
    int thickness;
    std::function<double(const ViewRecord&)> value;
  };
  std::vector<Curve> curves = {
      {"GT 5 mm", cv::Scalar(160, 60, 0), 3, [](const ViewRecord& r) { return r.truth.completeness_near; }},
      {"GT 2 cm", cv::Scalar(230, 160, 90), 1, [](const ViewRecord& r) { return r.truth.completeness_far; }},
      {"paper (2 cm)", cv::Scalar(60, 60, 60), 1, [](const ViewRecord& r) { return r.paper.completeness; }},
  };
  const cv::Scalar poi_colours[] = {cv::Scalar(40, 40, 220), cv::Scalar(40, 160, 40),
                                    cv::Scalar(200, 40, 200), cv::Scalar(0, 140, 220),
                                    cv::Scalar(140, 140, 0)};
  if (!records.empty()) {
    for (size_t p = 0; p < records.front().pois.size(); ++p) {
      curves.push_back(
          {"GT 5 mm " + records.front().pois[p].name, poi_colours[p % 5], 1,
           [p](const ViewRecord& r) { return p < r.pois.size() ? r.pois[p].truth.completeness_near : 0.0; }});
    }
  }
  for (size_t c = 0; c < curves.size(); ++c) {
    const Curve& curve = curves[c];
    for (size_t i = 0; i < records.size(); ++i) {
      const cv::Point a = chart.At(records[i].iteration, curve.value(records[i]));
      if (i > 0) {
        cv::line(img, chart.At(records[i - 1].iteration, curve.value(records[i - 1])), a, curve.colour,
                 curve.thickness, cv::LINE_AA);
      }
      cv::circle(img, a, 2 + curve.thickness / 2, curve.colour, -1, cv::LINE_AA);
    }
    chart.Key(static_cast<int>(c), curve.label, curve.colour, curve.thickness);
  }
  chart.Write(file);
}

}  // namespace frontel::eval
