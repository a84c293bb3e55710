#include "frontel/eval/plot.h"

#include <algorithm>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace frontel::eval {

void PlotCompleteness(const std::vector<ViewRecord>& records, const std::string& file) {
  const int w = 720, h = 440, left = 60, right = 190, top = 30, bottom = 50;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const int views = std::max(1, records.empty() ? 1 : records.back().iteration);
  auto to_px = [&](int view, double share) {
    return cv::Point(left + (w - left - right) * view / views,
                     h - bottom - static_cast<int>((h - top - bottom) * share));
  };
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
  for (int k = 0; k <= 10; ++k) {  // grid every 10 %
    const cv::Point a = to_px(0, k / 10.0), b = to_px(views, k / 10.0);
    cv::line(img, a, b, k == 0 ? black : grey);
    if (k % 2 == 0)
      cv::putText(img, std::to_string(k * 10) + "%", {8, a.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black);
  }
  cv::line(img, to_px(0, 0), to_px(0, 1), black);
  for (int v = 0; v <= views; ++v) {
    const cv::Point a = to_px(v, 0);
    cv::putText(img, std::to_string(v), {a.x - 4, h - bottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black);
  }
  cv::putText(img, "views after POI_INIT", {left + 120, h - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black);
  cv::putText(img, "completeness per view (frontel-eval)", {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black);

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
      const cv::Point a = to_px(records[i].iteration, curve.value(records[i]));
      if (i > 0) {
        cv::line(img, to_px(records[i - 1].iteration, curve.value(records[i - 1])), a, curve.colour,
                 curve.thickness, cv::LINE_AA);
      }
      cv::circle(img, a, 2 + curve.thickness / 2, curve.colour, -1, cv::LINE_AA);
    }
    const cv::Point key(w - right + 15, top + 20 + 20 * static_cast<int>(c));
    cv::line(img, key, key + cv::Point(20, 0), curve.colour, std::max(2, curve.thickness), cv::LINE_AA);
    cv::putText(img, curve.label, key + cv::Point(26, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, black);
  }
  if (!cv::imwrite(file, img)) throw std::runtime_error("cannot write " + file);
}

}  // namespace frontel::eval
