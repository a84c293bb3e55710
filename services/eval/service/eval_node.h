#pragma once
// frontel-eval on the bus: DEPTH_FRAME, OBSERVE, TSDF_ACK, POI_INIT,
// TASK_STATUS and the first CANDIDATE_VIEWS into an Evaluator; eval.json
// (and eval.md) rewritten in the output folder after every view. The
// candidate views are rendered for observability on a thread of their own,
// so the bus is served meanwhile. It also serves the oracle baseline:
// SCORE_REQUESTs with METHOD_ORACLE are answered with each view's count of
// the true points it shows that G has not acquired (once the views are
// rendered). Live it also records every message it used to
// eval_input.lcmlog, from which `frontel-eval offline` computes the same
// figures; offline feeds a log's events through the same subscriptions on
// a memq:// bus.

#include <future>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"
#include "frontel/eval/evaluator.h"
#include "frontel/score_request_t.hpp"

namespace frontel::eval {

class EvalNode {
 public:
  /// record_log: "" = record nothing.
  EvalNode(Bus& bus, const ChannelNames& channels, Evaluator& evaluator, std::string out_dir,
           std::function<DepthRender(const PinholeCamera&)> make_renderer, const std::string& record_log);
  ~EvalNode();
  EvalNode(const EvalNode&) = delete;
  EvalNode& operator=(const EvalNode&) = delete;

  bool done() const { return evaluator_.done(); }
  /// Takes the observability once its thread is done (wait: until it is);
  /// writes the outputs when views were computed.
  void Poll(bool wait);
  /// Waits for the observability, computes what is pending, writes the outputs.
  void Finish();
  /// Writes eval.json and eval.md (again); called after each view and at the end.
  void WriteOutputs();
  int64_t frames_used() const { return frames_used_; }

 private:
  void Record(const std::string& channel, const uint8_t* data, size_t size);
  /// Answers the oracle requests waiting for the visibility (all of them once it is known).
  void AnswerOracle();

  Bus& bus_;
  Evaluator& evaluator_;
  std::string out_dir_;
  std::function<DepthRender(const PinholeCamera&)> make_renderer_;
  std::unique_ptr<lcm::LogFile> log_;
  std::vector<Bus::SubscriptionId> subscriptions_;
  size_t records_written_ = 0;
  int64_t frames_used_ = 0;
  std::string score_result_channel_;
  bool have_views_ = false;
  std::unordered_map<std::string, size_t> view_index_;  ///< candidate view by its encoded pose
  /// Per candidate view, once rendered: what it shows within the
  /// observability's tolerance, and within near_m (what it would acquire:
  /// the oracle's gain; a face behind a thin wall counts as shown, never as
  /// acquired).
  std::future<std::vector<Visibility>> observability_;
  std::optional<Visibility> visibility_, acquirable_;
  std::vector<score_request_t> oracle_requests_;  ///< waiting for the visibility
};

/// Plays an lcm log's events on `bus` (memq://) one by one, each handled
/// (then on_event called) before the next; returns the events played.
int64_t PlayLog(Bus& bus, const std::string& log_file, const std::function<void()>& on_event = {});

}  // namespace frontel::eval
