// The model type and the linear-system helpers are included by real-time code (the MESO, the
// simulated rig): they must not pull in nlohmann/json (their JSON form is
// common/state_space_json.h). This file fails to compile if they do.
#include "common/linear_systems.h"
#include "common/state_space.h"

#ifdef INCLUDE_NLOHMANN_JSON_HPP_
#error "common/state_space.h or common/linear_systems.h includes nlohmann/json"
#endif

#include <gtest/gtest.h>

namespace vsds {
namespace {

// Without the JSON header the model is still a complete type: built, validated and copied, its
// notes shared by the copy.
TEST(StateSpaceHeader, TheModelTypeNeedsNoJson) {
  StateSpaceModel m;
  m.A = Eigen::MatrixXd::Constant(1, 1, -2.0);
  m.B = Eigen::MatrixXd::Ones(1, 1);
  m.C = Eigen::MatrixXd::Ones(1, 1);
  m.D = Eigen::MatrixXd::Zero(1, 1);
  EXPECT_EQ(m.Validate(), "");
  const StateSpaceModel copy = m;
  EXPECT_EQ(copy.notes, nullptr);
  EXPECT_EQ(copy.A(0, 0), -2.0);
}

}  // namespace
}  // namespace vsds
