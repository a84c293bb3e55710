// kdl_linkage.h's check in a program linked the wrong way round on purpose:
// Debian 12's OMPL loaded ahead of KDL (see CMakeLists.txt). The check must
// name OMPL, and KDL's solver must indeed fail here, the failure the check
// exists to prevent. (The right way round is checked in motion_test, where
// the numeric IK also runs.)

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>

#include "frontel/executive/kdl_linkage.h"

namespace frontel::executive {
namespace {

TEST(KdlLinkage, NamesOmplWhenItIsLoadedAheadOfKdl) {
  const std::string problem = KdlSvdLinkageProblem();
  EXPECT_THAT(problem, testing::HasSubstr("libompl"));
  EXPECT_THAT(problem, testing::HasSubstr("liborocos-kdl"));
}

TEST(KdlLinkageDeathTest, KdlsSolverFailsOnOmplsSvdCode) {
  // A planar three-link arm, one reachable goal.
  KDL::Chain chain;
  for (int i = 0; i < 3; ++i) {
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame(KDL::Vector(0.4, 0, 0))));
  }
  KDL::JntArray q_goal(3), q_init(3), q_out(3);
  q_goal(0) = 0.3, q_goal(1) = 0.5, q_goal(2) = -0.4;
  KDL::Frame goal;
  KDL::ChainFkSolverPos_recursive(chain).JntToCart(q_goal, goal);
  EXPECT_DEATH(
      {
        KDL::ChainIkSolverPos_LMA solver(chain);
        solver.CartToJnt(q_init, goal, q_out);
      },
      "didn't compute U");
}

}  // namespace
}  // namespace frontel::executive
