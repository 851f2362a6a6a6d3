// core/operator_params (the limits the operator tools check before sending) against the
// controller's own checks: each of its entries is accepted at its limits and refused just
// outside them by setParam() + validLive(), so the table and the receiver cannot drift apart.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "kitt/controller/params.hpp"
#include "kitt/core/operator_params.hpp"

namespace {

using kitt::controller::ControllerParams;
using kitt::controller::SetParamResult;
using kitt::core::OperatorParam;

constexpr int kJoints = 7;

// The controller takes @p value for @p name.
bool controllerAccepts(const std::string& name, double value) {
  ControllerParams p = kitt::controller::defaultParams(kJoints);
  // fi and fs are also tied (fs >= fi, hysteresis <= fi): each is tried where those hold.
  p.hysteresis = 0.0;
  p.fi = 0.0;
  p.fs = 1e9;
  if (kitt::controller::setParam(p, name, value) != SetParamResult::kOk) return false;
  return kitt::controller::validLive(p, kJoints);
}

TEST(OperatorParams, TheControllerEntriesAreTheControllersLimits) {
  int controller_entries = 0;
  for (const OperatorParam& e : kitt::core::operatorParams()) {
    if (std::string(e.receiver) != "controller") continue;
    ++controller_entries;
    SCOPED_TRACE(e.name);
    EXPECT_TRUE(controllerAccepts(e.name, e.min));
    EXPECT_TRUE(kitt::core::checkOperatorParam(e.name, e.min).empty());
    const double below = e.min - 1e-9;
    EXPECT_FALSE(controllerAccepts(e.name, below));
    EXPECT_FALSE(kitt::core::checkOperatorParam(e.name, below).empty());
    const double high = std::isinf(e.max) ? 1e6 : e.max;
    EXPECT_EQ(controllerAccepts(e.name, high), kitt::core::checkOperatorParam(e.name, high).empty());
    if (!std::isinf(e.max)) {
      EXPECT_FALSE(controllerAccepts(e.name, e.max + 1e-9));
      EXPECT_FALSE(kitt::core::checkOperatorParam(e.name, e.max + 1e-9).empty());
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(controllerAccepts(e.name, nan));
    EXPECT_FALSE(kitt::core::checkOperatorParam(e.name, nan).empty());
  }
  EXPECT_EQ(controller_entries, 3);  // fi, fs, c
}

TEST(OperatorParams, ARefusalNamesTheParameterTheValueAndTheLimit) {
  EXPECT_EQ(kitt::core::checkOperatorParam("eta", 1.5), "eta = 1.5: expected 0..1");
  EXPECT_EQ(kitt::core::checkOperatorParam("fi", -2.0), "fi = -2: expected a finite value >= 0 N");
  EXPECT_EQ(kitt::core::checkOperatorParam("k_ee", -2.0), "");  // not in the table: the receiver's
  EXPECT_EQ(kitt::core::findOperatorParam("k_ee"), nullptr);
}

}  // namespace
