#include "services/eval/service/eval_node.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <unordered_map>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/candidate_views_t.hpp"
#include "frontel/common/durable_file.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/eval/plot.h"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_status_t.hpp"

namespace frontel::eval {
namespace {

namespace fs = std::filesystem;

constexpr int kDepthFrameQueue = 240;  // DEPTH_FRAMEs waiting while a handler runs (8 s at 30 Hz)

void WriteText(const std::string& file, const std::string& text) {
  WriteFileDurably(file, {{text.data(), text.size()}});
}

/// A pose's encoded bytes: the oracle's requests repeat the announced views exactly.
std::string PoseKey(const pose_t& pose) {
  std::string key(sizeof pose.position + sizeof pose.orientation, '\0');
  std::memcpy(key.data(), pose.position, sizeof pose.position);
  std::memcpy(key.data() + sizeof pose.position, pose.orientation, sizeof pose.orientation);
  return key;
}

std::string Percent(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f %%", x * 100);
  return b;
}

std::string Markdown(const std::vector<ViewRecord>& records) {
  std::string md =
      "# Reconstruction figures (frontel-eval)\n\n"
      "Paper metric (Sec. IV-B): T = initial-scan points in the POIs, G = points of the frames taken at "
      "rest\n"
      "while observing after POI_INIT, Q_t = points of G within 2 cm of t. Ground truth: true surface points "
      "in\n"
      "the POIs that some candidate view shows; completeness at 5 mm and 2 cm from G; accuracy = share of G "
      "in\n"
      "the POIs within 5 mm of the truth (services/eval/README.md).\n\n"
      "| view | |T| | |G| | completeness (paper) | Q_t mean | Q_t std | observable | GT 5 mm | GT 2 cm | "
      "accuracy 5 mm "
      "| mean distance |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : records) {
    char row[512];
    std::snprintf(row, sizeof row,
                  "| %d | %lld | %lld | %s | %.1f | %.1f | %lld%s | %s | %s | %s | %.2f mm |\n", r.iteration,
                  static_cast<long long>(r.paper.t_points), static_cast<long long>(r.paper.g_points),
                  Percent(r.paper.completeness).c_str(), r.paper.mean_quality, r.paper.std_quality,
                  static_cast<long long>(r.truth.observable_points), r.observability_known ? "" : " (all)",
                  Percent(r.truth.completeness_near).c_str(), Percent(r.truth.completeness_far).c_str(),
                  Percent(r.truth.accuracy).c_str(), r.truth.mean_distance_m * 1000);
    md += row;
  }
  if (!records.empty() && !records.back().pois.empty()) {
    // Per POI at the last view (a task on stations names each station's POIs as it gets there).
    md += "\n## Per POI after view " + std::to_string(records.back().iteration) +
          "\n\n| POI | |T| | |G| | completeness (paper) | observable | GT 5 mm | GT 2 cm | accuracy 5 mm |\n"
          "|---|---|---|---|---|---|---|---|\n";
    for (const auto& p : records.back().pois) {
      char row[512];
      std::snprintf(row, sizeof row, "| %s | %lld | %lld | %s | %lld%s | %s | %s | %s |\n", p.name.c_str(),
                    static_cast<long long>(p.paper.t_points), static_cast<long long>(p.paper.g_points),
                    Percent(p.paper.completeness).c_str(), static_cast<long long>(p.truth.observable_points),
                    p.observability_known ? "" : " (all)", Percent(p.truth.completeness_near).c_str(),
                    Percent(p.truth.completeness_far).c_str(), Percent(p.truth.accuracy).c_str());
      md += row;
    }
  }
  return md;
}

}  // namespace

EvalNode::EvalNode(Bus& bus, const ChannelNames& channels, Evaluator& evaluator, std::string out_dir,
                   std::function<DepthRender(const PinholeCamera&)> make_renderer,
                   const std::string& record_log)
    : bus_(bus),
      evaluator_(evaluator),
      out_dir_(std::move(out_dir)),
      make_renderer_(std::move(make_renderer)),
      score_result_channel_(channels.score_result) {
  fs::create_directories(out_dir_);
  if (!record_log.empty()) {
    log_ = std::make_unique<lcm::LogFile>(record_log, "w");
    if (!log_->good()) throw std::runtime_error("cannot write " + record_log);
  }
  // Each handler: decode (the bus guard counts what does not), feed the
  // evaluator, record what was used, write when a view was computed.
  auto handle = [this](const std::string& channel, auto decoded) {
    subscriptions_.push_back(bus_.SubscribeRaw(
        channel, [this, decoded](const uint8_t* data, size_t size, const MessageInfo& info) {
          const size_t before = evaluator_.records().size();
          if (!decoded(data, size, info)) return;
          Record(info.channel, data, size);
          if (evaluator_.records().size() != before) WriteOutputs();
        }));
  };
  handle(channels.depth_frame, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    depth_frame_t frame{};
    if (!bus_.Decode(data, size, info.channel, frame)) return false;
    if (!evaluator_.WantsFrame(frame.arm_at_rest, frame.image.sensor_utime)) return false;
    cv::Mat depth_m;
    DecodeDepth(frame.image).convertTo(depth_m, CV_32F, frame.image.depth_unit_m);
    evaluator_.OnDepthFrame(depth_m, CameraFromLcm(frame.image.intrinsics), PoseFromLcm(frame.X_WC),
                            frame.arm_at_rest, frame.image.sensor_utime);
    ++frames_used_;
    return true;
  });
  // LCM keeps 30 messages per subscription while a handler runs and drops
  // the rest: POI_INIT (sampling the true meshes, ~3 s here) outlasted that,
  // and the first view's frames, which arrive meanwhile, were lost (its
  // figures 0 %). 8 s of frames at 30 Hz, held only while the node is busy.
  bus_.SetQueueCapacity(subscriptions_.back(), kDepthFrameQueue);
  handle(channels.observe, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    observe_t observe{};
    if (!bus_.Decode(data, size, info.channel, observe)) return false;
    evaluator_.OnObserve(observe.request_id, observe.num_frames, observe.after_utime);
    return true;
  });
  handle(channels.tsdf_ack, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    request_ack_t ack{};
    if (!bus_.Decode(data, size, info.channel, ack) || ack.request_type != request_ack_t::REQUEST_OBSERVE) {
      return false;
    }
    evaluator_.OnObserveAck(ack.request_id, ack.status == request_ack_t::STATUS_OK);
    return true;
  });
  handle(channels.poi_init, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    poi_init_t init{};
    if (!bus_.Decode(data, size, info.channel, init)) return false;
    std::vector<Poi> pois;
    for (const poi_t& p : init.pois) pois.push_back(PoiFromLcm(p));
    evaluator_.OnPoiInit(pois);
    return true;
  });
  handle(channels.candidate_views, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    if (have_views_ || !evaluator_.poi_init() || !evaluator_.camera()) return false;
    candidate_views_t announced{};
    if (!bus_.Decode(data, size, info.channel, announced)) return false;
    have_views_ = true;
    std::vector<Eigen::Isometry3d> views;
    for (const auto& pose : announced.X_WC) {
      view_index_.emplace(PoseKey(pose), views.size());
      views.push_back(PoseFromLcm(pose));
    }
    if (!evaluator_.params().observability) {
      AnswerOracle();
      return true;
    }
    std::vector<bool> skip = evaluator_.PossibleViewFlags(views);
    const auto possible = std::count(skip.begin(), skip.end(), true);
    skip.flip();
    FRONTEL_LOG(Info) << "observability: " << possible << " of " << views.size()
                      << " candidate views (the rest start inside an object)";
    // Copies: the thread owns what it reads.
    observability_ = std::async(std::launch::async, [views = std::move(views), skip = std::move(skip),
                                                     truth = evaluator_.truth(), camera = *evaluator_.camera(),
                                                     make = make_renderer_,
                                                     tolerances = std::vector<double>{
                                                         evaluator_.params().visibility_tolerance_m,
                                                         evaluator_.params().near_m}] {
      return ComputeVisibility(truth, views, camera, make(camera), tolerances, skip);
    });
    return true;
  });
  handle(channels.score_request, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    score_request_t request{};
    if (!bus_.Decode(data, size, info.channel, request)) return false;
    if (request.method != score_request_t::METHOD_ORACLE) return false;
    oracle_requests_.push_back(std::move(request));
    AnswerOracle();
    return true;
  });
  handle(channels.task_status, [this](const uint8_t* data, size_t size, const MessageInfo& info) {
    task_status_t status{};
    if (!bus_.Decode(data, size, info.channel, status)) return false;
    const auto state = status.state == task_status_t::STATE_DONE     ? Evaluator::TaskState::kDone
                       : status.state == task_status_t::STATE_FAILED ? Evaluator::TaskState::kFailed
                                                                     : Evaluator::TaskState::kRunning;
    if (state == Evaluator::TaskState::kRunning) return false;
    const bool was_done = evaluator_.done();
    Poll(true);
    evaluator_.OnTaskState(state);
    if (evaluator_.done() && !was_done) WriteOutputs();
    return true;
  });
}

EvalNode::~EvalNode() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
}

void EvalNode::Poll(bool wait) {
  if (!observability_.valid()) return;
  if (!wait && observability_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  const size_t before = evaluator_.records().size();
  std::vector<Visibility> shown = observability_.get();  // rethrows what the thread threw
  visibility_ = std::move(shown[0]);
  acquirable_ = std::move(shown[1]);
  evaluator_.SetObservable(visibility_->Union());
  if (evaluator_.records().size() != before) WriteOutputs();
  AnswerOracle();
}

void EvalNode::AnswerOracle() {
  const bool known = visibility_.has_value() || (have_views_ && !evaluator_.params().observability);
  if (oracle_requests_.empty() || !known) return;
  const std::vector<bool>& acquired = evaluator_.AcquiredTruth();
  for (const score_request_t& request : oracle_requests_) {
    score_result_t result{};
    result.request_id = request.request_id;
    result.scorer_id = "frontel-eval";
    result.method = score_request_t::METHOD_ORACLE;
    result.backend = "ground truth";
    result.shard_index = 0;
    result.num_shards = 1;
    result.map_version = request.min_map_version;
    result.status = score_result_t::STATUS_OK;
    if (!visibility_) {
      result.status = score_result_t::STATUS_REJECTED;
      result.error = "the oracle needs the candidate views rendered (services.frontel-eval.observability: true)";
    }
    for (int32_t i = 0; i < request.num_views && result.status == score_result_t::STATUS_OK; ++i) {
      const auto it = view_index_.find(PoseKey(request.X_WC[static_cast<size_t>(i)]));
      if (it == view_index_.end()) {
        result.status = score_result_t::STATUS_REJECTED;
        result.error = "view " + std::to_string(i) + " is not one of the announced CANDIDATE_VIEWS";
        break;
      }
      result.view_indices.push_back(i);
      result.gains.push_back(static_cast<float>(acquirable_->CountShownNotIn(it->second, acquired)));
    }
    if (result.status != score_result_t::STATUS_OK) {
      result.view_indices.clear();
      result.gains.clear();
      FRONTEL_LOG(Warn) << "oracle SCORE_REQUEST " << request.request_id << ": " << result.error;
    }
    result.num_views = static_cast<int32_t>(result.gains.size());
    result.utime = NowUtime();
    bus_.Publish(score_result_channel_, result);
  }
  oracle_requests_.clear();
}

void EvalNode::Finish() {
  Poll(true);
  evaluator_.Finish();
  WriteOutputs();
}

void EvalNode::Record(const std::string& channel, const uint8_t* data, size_t size) {
  if (!log_) return;
  lcm::LogEvent event{};
  event.timestamp = NowUtime();
  event.channel = channel;
  event.datalen = static_cast<int32_t>(size);
  event.data = const_cast<uint8_t*>(data);
  if (log_->writeEvent(&event) != 0) throw std::runtime_error("cannot write to the input log");
}

void EvalNode::WriteOutputs() {
  const auto& records = evaluator_.records();
  WriteText(out_dir_ + "/eval.json", RecordsToJson(records, evaluator_.params()) + "\n");
  WriteText(out_dir_ + "/eval.md", Markdown(records));
  if (!records.empty()) PlotCompleteness(records, out_dir_ + "/completeness.png");
  for (; records_written_ < records.size(); ++records_written_) {
    const ViewRecord& r = records[records_written_];
    FRONTEL_LOG(Info) << "view " << r.iteration << ": completeness paper " << Percent(r.paper.completeness)
                      << " (Q_t " << r.paper.mean_quality << "), ground truth "
                      << Percent(r.truth.completeness_near) << " at 5 mm, "
                      << Percent(r.truth.completeness_far) << " at 2 cm, accuracy "
                      << Percent(r.truth.accuracy);
  }
}

int64_t PlayLog(Bus& bus, const std::string& log_file, const std::function<void()>& on_event) {
  lcm::LogFile log(log_file, "r");
  if (!log.good()) throw std::runtime_error("cannot read the log " + log_file);
  int64_t n = 0;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    bus.PublishRaw(e->channel, e->data, static_cast<size_t>(e->datalen));
    while (bus.SpinOnce(0.0)) {
    }
    if (on_event) on_event();
    ++n;
  }
  return n;
}

}  // namespace frontel::eval
