#pragma once
// The task's own report (paper Sec. IV): the unknown-voxel curve (Fig. 7)
// and the per-iteration phase table (Table II), written as report.json and
// a readable report.md. The reconstruction figures (Table III) are
// frontel-eval's; the renders of the map (Fig. 6, 8) and of each view's
// predicted o_ij (Fig. 10) are frontel-scorer report-renders'.

#include <string>

#include "frontel/executive/task_progress.h"
#include "services/executive/service/task_config.h"

namespace frontel::executive {

/// report.json, report.md and unknown_voxels.png in `folder`.
void WriteReport(const TaskProgress& progress, const TaskSpec& task, const std::string& folder);

}  // namespace frontel::executive
