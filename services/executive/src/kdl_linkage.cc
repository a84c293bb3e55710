#include "frontel/executive/kdl_linkage.h"

#include <dlfcn.h>

namespace frontel::executive {
namespace {

// Itanium-mangled names: Eigen::JacobiSVD<Eigen::MatrixXd, ColPivHouseholderQRPreconditioner>::allocate(long,
// long, unsigned), the first out-of-line SVD function KDL's solver calls, and KDL::ChainIkSolverPos_LMA::CartToJnt,
// which only KDL defines (its file names KDL's library).
constexpr const char* kSvdAllocate = "_ZN5Eigen9JacobiSVDINS_6MatrixIdLin1ELin1ELi0ELin1ELin1EEELi2EE8allocateEllj";
constexpr const char* kKdlLmaCartToJnt =
    "_ZN3KDL20ChainIkSolverPos_LMA9CartToJntERKNS_8JntArrayERKNS_5FrameERS1_";

std::string FileOf(const void* address) {
  Dl_info info{};
  return address && dladdr(address, &info) && info.dli_fname ? info.dli_fname : "";
}

}  // namespace

std::string KdlSvdLinkageProblem() {
  // RTLD_DEFAULT searches the global scope in the order the loader binds
  // KDL's own references to (KDL is not linked -Bsymbolic).
  const void* allocate = dlsym(RTLD_DEFAULT, kSvdAllocate);
  if (!allocate) return "";  // no copy outside KDL's inlined code: nothing to be handed the wrong one
  const std::string kdl = FileOf(dlsym(RTLD_DEFAULT, kKdlLmaCartToJnt));
  if (kdl.empty()) return "";  // KDL's solver is not in this process
  const std::string used = FileOf(allocate);
  if (used == kdl || used == FileOf(reinterpret_cast<const void*>(&KdlSvdLinkageProblem))) return "";
  return "KDL's IK solver would run Eigen's JacobiSVD<MatrixXd> code from " + used + ", loaded before " + kdl +
         " and built on another Eigen layout (Debian 12's OMPL carries Eigen 3.3's, KDL Eigen 3.4's): link "
         "orocos-kdl ahead of that library (services/executive/CMakeLists.txt)";
}

}  // namespace frontel::executive
