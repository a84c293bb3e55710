#pragma once
// Whether KDL's IK solver runs its own copy of Eigen's SVD in this process.
//
// Eigen is header-only, so every library that uses JacobiSVD<MatrixXd> carries
// out-of-line copies of its member functions as weak symbols, and the dynamic
// linker hands one copy (the first library in its search order that has one)
// to every library in the process. Debian 12's OMPL (libompl.so.16) was built
// on Eigen 3.3, KDL on Eigen 3.4, whose JacobiSVD keeps its flags at other
// offsets. With OMPL ahead of KDL, KDL's Levenberg-Marquardt solver has its
// SVD allocated by OMPL's code and fails an Eigen assertion (or, with
// assertions off, reads flags that were never set) at its first step.
// The executive links KDL before OMPL; this check proves it at start-up, so a
// changed link line fails loudly rather than inside an IK call.

#include <string>

namespace frontel::executive {

/// Empty when KDL's JacobiSVD<MatrixXd>::allocate resolves to KDL itself (or to
/// this program, built on KDL's Eigen); otherwise which library it resolves to
/// and what to do about it.
std::string KdlSvdLinkageProblem();

}  // namespace frontel::executive
