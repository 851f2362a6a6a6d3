#include "kitt/core/operator_params.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace kitt::core {

namespace {
constexpr double kNoLimit = std::numeric_limits<double>::infinity();
}  // namespace

const std::vector<OperatorParam>& operatorParams() {
  static const std::vector<OperatorParam> kTable = {
      {"fi", "controller", 0.0, kNoLimit, "N", "interaction threshold on ||f_e||"},
      {"fs", "controller", 0.0, kNoLimit, "N", "safety threshold on ||f_e|| (fs >= fi)"},
      {"c", "controller", 0.0, kNoLimit, "m/(N s)", "interaction compliance"},
      {"eta", "learner", 0.0, 1.0, "", "forgetting factor of the refinement"},
  };
  return kTable;
}

const OperatorParam* findOperatorParam(const std::string& name) {
  for (const OperatorParam& p : operatorParams()) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

std::string operatorParamLimit(const OperatorParam& p) {
  std::ostringstream s;
  if (std::isinf(p.max)) {
    s << "a finite value >= " << p.min;
  } else {
    s << p.min << ".." << p.max;
  }
  return s.str();
}

std::string checkOperatorParam(const std::string& name, double value) {
  const OperatorParam* p = findOperatorParam(name);
  if (p == nullptr) return "";
  if (std::isfinite(value) && value >= p->min && value <= p->max) return "";
  std::ostringstream s;
  s << name << " = " << value << ": expected " << operatorParamLimit(*p)
    << (p->unit[0] != '\0' ? std::string(" ") + p->unit : std::string());
  return s.str();
}

}  // namespace kitt::core
