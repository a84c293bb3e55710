#include "services/scorer/service/render_follower.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/durable_file.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/view_image_png.h"

namespace frontel::scorer {
namespace {

namespace fs = std::filesystem;
constexpr double kPollPeriodS = 0.05;
constexpr int64_t kMaxPixels = 4096 * 4096;  // as a SCORE_REQUEST's

std::string MapFile(int iteration) { return "map_" + std::to_string(iteration) + ".png"; }
std::string ViewFile(int iteration) { return "view_" + std::to_string(iteration) + "_oij.png"; }

/// "" when a TASK_STATUS's target can be drawn, else why not.
std::string CheckTarget(const task_status_t& s) {
  const int64_t pixels = static_cast<int64_t>(s.target_intrinsics.width) * s.target_intrinsics.height;
  if (s.target_intrinsics.width <= 0 || s.target_intrinsics.height <= 0 || pixels > kMaxPixels) {
    return "target_intrinsics " + std::to_string(s.target_intrinsics.width) + "x" +
           std::to_string(s.target_intrinsics.height) + " (at most " + std::to_string(kMaxPixels) +
           " pixels)";
  }
  double q2 = 0;
  for (double q : s.target_X_WC.orientation) {
    if (!std::isfinite(q)) return "target_X_WC has a non-finite orientation";
    q2 += q * q;
  }
  if (std::abs(q2 - 1) > 1e-3) return "target_X_WC's quaternion is not unit length";
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(s.target_X_WC.position[i]) || !std::isfinite(s.target_volume_center_W[i])) {
      return "target_X_WC or target_volume_center_W is not finite";
    }
  }
  if (!(s.target_volume_size_m > 0) || !std::isfinite(s.target_volume_size_m)) {
    return "target_volume_size_m " + std::to_string(s.target_volume_size_m) + " is not > 0";
  }
  return "";
}

}  // namespace

RenderFollower::RenderFollower(Bus& bus, const ChannelNames& channels, const ScorerParams& params,
                               std::string out_dir, std::string client_id, Heartbeat* heartbeat)
    : bus_(bus), channels_(channels), params_(params), out_dir_(std::move(out_dir)), heartbeat_(heartbeat) {
  fs::create_directories(out_dir_);
  sync_ = std::make_unique<map::SyncClientNode>(bus_, channels_, params_.sync, std::move(client_id));
  subscription_ = bus_.Subscribe<task_status_t>(
      channels_.task_status, [this](const task_status_t& s, const MessageInfo&) { OnStatus(s); });
  poll_timer_ = bus_.AddTimer(kPollPeriodS, [this] { Poll(); });
  sync_->RequestUpdate();
  if (heartbeat_ != nullptr) {
    counters_registration_ =
        heartbeat_->AddCounters([this](const Heartbeat::CounterSink& put) { PutCounters(put); });
  }
}

RenderFollower::~RenderFollower() {
  bus_.Unsubscribe(subscription_);
  bus_.CancelTimer(poll_timer_);
}

void RenderFollower::OnStatus(const task_status_t& s) {
  ++counters_.statuses;
  if (s.task_id != task_id_) {
    // Another task: its pictures start afresh (the same names again).
    if (!task_id_.empty()) FRONTEL_LOG(Info) << "task " << task_id_ << " left for task " << s.task_id;
    task_id_ = s.task_id;
    maps_due_.clear();
    views_done_.clear();
    view_due_.reset();
    entries_.clear();
    spheres_.clear();
    FRONTEL_LOG(Info) << "following task " << task_id_ << " into " << out_dir_;
  }
  if (s.num_pois > 0) {
    spheres_.clear();
    for (const auto& p : s.pois)
      spheres_.push_back(Sphere{{p.center_W[0], p.center_W[1], p.center_W[2]}, p.radius_m});
  }
  if (s.map_version >= 0 && s.iteration >= 0) {
    const auto it = entries_.find(s.iteration);
    const bool done = it != entries_.end() && (it->second.map_version >= 0 || it->second.map_missed);
    if (!done) maps_due_.emplace(s.iteration, s.map_version);
  }
  if (s.has_target) {
    const int iteration = s.iteration + 1;
    const auto done = views_done_.find(iteration);
    const bool drawn = done != views_done_.end() && done->second == s.target_view;
    const bool queued =
        view_due_ && view_due_->iteration == iteration && view_due_->status.target_view == s.target_view;
    if (!drawn && !queued) view_due_ = DueView{iteration, s};
  }
}

void RenderFollower::Poll() {
  const map::SyncClient& client = sync_->client();
  if (client.syncing()) return;  // its blocks are part old, part new
  const int64_t version = client.synced_version();
  bool changed = false;
  for (auto it = maps_due_.begin(); it != maps_due_.end();) {
    const auto [iteration, wanted] = *it;
    if (version < wanted) {
      ++it;
      continue;
    }
    if (version == wanted) {
      changed |= DrawMap(iteration, wanted);
    } else {
      FRONTEL_LOG(Warn) << MapFile(iteration) << " left out: the map is at version " << version
                        << ", past the view's " << wanted;
      ++counters_.missed;
      entries_[iteration].map_missed = true;
      changed = true;
    }
    it = maps_due_.erase(it);
  }
  if (view_due_) {
    const DueView due = *view_due_;
    const int64_t wanted = due.status.target_map_version;
    if (version >= wanted) {
      view_due_.reset();
      views_done_[due.iteration] = due.status.target_view;
      if (version == wanted) {
        changed |= DrawView(due);
      } else {
        FRONTEL_LOG(Warn) << ViewFile(due.iteration) << " left out: the map is at version " << version
                          << ", past the version " << wanted << " the view was scored on";
        ++counters_.missed;
        entries_[due.iteration].view_missed = true;
        changed = true;
      }
    }
  }
  if (changed) {
    try {
      WriteIndex();
    } catch (const std::exception& e) {
      ++counters_.failed;
      FRONTEL_LOG(Error) << e.what();
    }
  }
}

bool RenderFollower::DrawMap(int iteration, int64_t version) {
  Entry& entry = entries_[iteration];
  const Stopwatch clock;
  try {
    if (spheres_.empty()) throw std::runtime_error("TASK_STATUS names no POIs to frame");
    WriteMapPng(DiskBlocksOf(sync_->client().blocks(), params_.cull_cell_m), spheres_,
                params_.report_renders.map_width, params_.report_renders.map_height,
                params_.report_renders.threads, (fs::path(out_dir_) / MapFile(iteration)).string());
  } catch (const std::exception& e) {
    ++counters_.failed;
    FRONTEL_LOG(Error) << MapFile(iteration) << ": " << e.what();
    return false;
  }
  entry.map_version = version;
  ++counters_.maps_written;
  FRONTEL_LOG(Info) << "wrote " << MapFile(iteration) << " (map version " << version << ", "
                    << clock.ElapsedSeconds() << " s)";
  return true;
}

bool RenderFollower::DrawView(const DueView& due) {
  const task_status_t& s = due.status;
  const Stopwatch clock;
  try {
    const std::string problem = CheckTarget(s);
    if (!problem.empty()) throw std::invalid_argument("TASK_STATUS: " + problem);
    const PinholeCamera camera = CameraFromLcm(s.target_intrinsics);
    const CpuSplatter splatter(camera, params_.report_renders.threads);  // throws for a bad camera
    View view;
    view.X_WC = PoseFromLcm(s.target_X_WC);
    view.volume_center_W = Eigen::Vector3d(s.target_volume_center_W[0], s.target_volume_center_W[1],
                                           s.target_volume_center_W[2]);
    view.volume_size_m = s.target_volume_size_m;
    WriteViewImagePng(
        splatter.Render(DiskBlocksOf(sync_->client().blocks(), params_.cull_cell_m), view, true),
        (fs::path(out_dir_) / ViewFile(due.iteration)).string(), camera.min_range_m, camera.max_range_m);
  } catch (const std::exception& e) {
    ++counters_.failed;
    FRONTEL_LOG(Error) << ViewFile(due.iteration) << ": " << e.what();
    return false;
  }
  Entry& entry = entries_[due.iteration];
  entry.has_view = true;
  entry.view_missed = false;
  entry.poi = s.target_poi;
  entry.view = s.target_view;
  entry.gain = s.target_gain;
  entry.scored_version = s.target_map_version;
  ++counters_.views_written;
  FRONTEL_LOG(Info) << "wrote " << ViewFile(due.iteration) << " (candidate " << s.target_view << " of "
                    << s.target_poi << ", map version " << s.target_map_version << ", "
                    << clock.ElapsedSeconds() << " s)";
  return true;
}

void RenderFollower::WriteIndex() const {
  std::ostringstream md;
  md << "# Renders of task " << task_id_ << " (frontel-scorer report-renders)\n\n"
     << "The map after each view: surfels grey (shaded), frontels within " << kMapFrontelMarginM * 100
     << " cm of the POIs orange, from one camera above and in front of the POIs (paper Fig. 6, 8). "
     << "The predicted o_ij of each chosen view on the map it was scored on (eq. 7; surfels blue, frontels "
        "red "
        "to yellow, light when near, as Fig. 10).\n\n";
  auto map_line = [&](int i, const Entry& e) {
    if (e.map_version >= 0) {
      md << "the map after it (version " << e.map_version << "): ![map " << i << "](" << MapFile(i)
         << ")\n\n";
    } else if (e.map_missed) {
      md << "the map after it: not drawn (the map had passed its version when the follower got to it)\n\n";
    } else {
      md << "the map after it: not yet\n\n";
    }
  };
  for (const auto& [i, e] : entries_) {
    if (i == 0) {
      md << "## The first view (before any chosen one)\n\n";
    } else {
      md << "## View " << i;
      if (e.has_view) {
        md << ": " << e.poi << ", candidate " << e.view << ", predicted gain " << e.gain << "\n\n"
           << "predicted o_ij (map version " << e.scored_version << "): ![o_ij " << i << "](" << ViewFile(i)
           << ")\n\n";
      } else {
        md << "\n\npredicted o_ij: "
           << (e.view_missed ? "not drawn (the map had passed the version it was scored on)" : "not drawn")
           << "\n\n";
      }
    }
    map_line(i, e);
  }
  const std::string text = md.str();
  WriteFileDurably((fs::path(out_dir_) / "renders.md").string(), {{text.data(), text.size()}});
}

void RenderFollower::PutCounters(const Heartbeat::CounterSink& put) const {
  put("statuses", counters_.statuses);
  put("maps_written", counters_.maps_written);
  put("views_written", counters_.views_written);
  put("missed", counters_.missed);
  put("failed", counters_.failed);
  put("map_version", sync_->client().synced_version());
  put("map_digest", map::DigestCounter(sync_->client().synced_digest_hash()));
}

}  // namespace frontel::scorer
