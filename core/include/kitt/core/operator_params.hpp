#pragma once
/// @file
/// The parameters an operator sets live (TEACH_COMMAND SET_PARAMS, kitt-teach `set`, the
/// console's panel): name, owner, unit and the range its owner accepts. One table for the
/// receivers and the tools that check before sending (the learner checks eta with it; the
/// controller's own checks, controller/src/params.cpp, are tested against it).
///
/// RT-safe: no (strings); used in command handlers and tools, never in a control step.

#include <string>
#include <vector>

namespace kitt::core {

struct OperatorParam {
  const char* name;      ///< the SET_PARAMS name
  const char* receiver;  ///< who owns it: "controller" or "learner"
  double min;            ///< smallest accepted value (inclusive)
  double max;            ///< largest accepted value (inclusive; +infinity: no upper limit)
  const char* unit;      ///< SI unit ("" for none)
  const char* what;      ///< one line for a person
};

/// fi, fs (N), c (m/(N s)) of the controller; eta of the learner.
const std::vector<OperatorParam>& operatorParams();

/// The entry of @p name, or null when it is not in the table.
const OperatorParam* findOperatorParam(const std::string& name);

/// The range of @p p as a person reads it ("0..1", "a finite value >= 0").
std::string operatorParamLimit(const OperatorParam& p);

/// "" when @p value is finite and in the range of @p name (or @p name is not in the table),
/// otherwise why not, naming the parameter, the value and the limit.
std::string checkOperatorParam(const std::string& name, double value);

}  // namespace kitt::core
