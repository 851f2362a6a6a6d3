// libFuzzer target for the learner's demonstration CSV reader (readDemonstrationCsv, the input of
// kitt-learn). Each input is written to a scratch file and read.
//
// Invariants: the reader throws only core::ConfigError; what it returns has a name per dimension,
// strictly increasing finite times, finite samples and a positive sample period (the median
// step), so validateDemonstration accepts it for as many states as it has samples; and the CSV
// that formatTrajectoryCsv writes of it reads back bit-exactly.

#include <cstring>

#include "fuzz_util.hpp"
#include "kitt/core/check.hpp"
#include "kitt/learner/demonstration.hpp"

namespace {

using kitt::fuzz::check;
using kitt::learner::Demonstration;

bool sameBits(const kitt::learner::Matrix& a, const kitt::learner::Matrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static kitt::fuzz::ScratchFile file(".csv");
  static kitt::fuzz::ScratchFile again_file(".again.csv");
  Demonstration d;
  try {
    d = kitt::learner::readDemonstrationCsv(file.write(data, size));
  } catch (const kitt::core::ConfigError&) {
    return 0;
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("readDemonstrationCsv", e.what());
  }
  const auto T = d.t.size();
  const auto D = d.position.rows();
  check(T >= 1 && D >= 1 && d.position.cols() == T, "sizes");
  check(static_cast<Eigen::Index>(d.dim_names.size()) == D, "one name per dimension");
  for (const std::string& name : d.dim_names) check(!name.empty(), "empty dimension name");
  check(d.t.allFinite() && d.position.allFinite(), "non-finite value accepted");
  for (Eigen::Index k = 1; k < T; ++k) check(d.t(k) > d.t(k - 1), "time does not increase");
  check(std::isfinite(d.sample_period) && d.sample_period > 0.0, "sample period");
  if (T >= 2) {
    check(kitt::learner::validateDemonstration(d, static_cast<int>(T)).empty(),
          "validateDemonstration rejects what the reader returned");
  }

  const std::string text = kitt::learner::formatTrajectoryCsv(d.t, d.position, d.dim_names);
  Demonstration back;
  try {
    back = kitt::learner::readDemonstrationCsv(
        again_file.write(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("readDemonstrationCsv(formatTrajectoryCsv(d))", e.what());
  }
  check(back.dim_names == d.dim_names, "names do not round-trip");
  check(sameBits(back.t, d.t) && sameBits(back.position, d.position),
        "samples do not round-trip bit-exactly");
  return 0;
}
