// libFuzzer target for the learner's model file reader (parseModelJson, what the store and
// kitt-learn read back). A model file carries an FNV-1a checksum of its "model" object, which
// random bytes never match; so each input is parsed as it is, and, when it is a JSON object with a
// "model", once more with the checksum recomputed, which lets the fuzzer reach every field check.
//
// Invariants: the reader throws only core::ConfigError; an accepted model passes checkModel, has
// a name per dimension (or none) and a well-formed reference; formatModelJson of it reads back to
// the same text (a model the store loads can be written and loaded again); and its reference
// trajectory (50 samples) is either refused with ConfigError or has the model's dimension.

#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "fuzz_util.hpp"
#include "kitt/core/check.hpp"
#include "kitt/learner/model_file.hpp"

namespace {

using kitt::fuzz::check;
using kitt::learner::PrimitiveModel;

void parseAndCheck(const std::string& text) {
  PrimitiveModel m;
  try {
    m = kitt::learner::parseModelJson(text, "fuzz");
  } catch (const kitt::core::ConfigError&) {
    return;
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("parseModelJson", e.what());
  }
  const kitt::learner::HmmModel& h = m.hmm;
  check(kitt::learner::checkModel(h).empty(), "accepted model fails checkModel");
  check(m.dim_names.empty() || static_cast<int>(m.dim_names.size()) == h.dim, "dim_names");
  if (m.reference) {
    check(m.reference->t.size() >= 2 && m.reference->position.rows() == h.dim &&
              m.reference->position.cols() == m.reference->t.size(),
          "reference sizes");
  }

  std::string once;
  try {
    once = kitt::learner::formatModelJson(m);
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("formatModelJson of an accepted model", e.what());
  }
  PrimitiveModel back;
  try {
    back = kitt::learner::parseModelJson(once, "fuzz-again");
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("parseModelJson(formatModelJson(parseModelJson(x)))", e.what());
  }
  check(kitt::learner::formatModelJson(back) == once, "model file round trip is not stable");

  kitt::learner::GenerationRequest request;
  request.method = m.method;
  request.num_samples = 50;
  try {
    const kitt::learner::Trajectory tr = m.trajectory(request);
    check(tr.position.rows() == h.dim && tr.t.size() == tr.position.cols(), "trajectory sizes");
  } catch (const kitt::core::ConfigError&) {
  } catch (const std::exception& e) {
    kitt::fuzz::unexpected("PrimitiveModel::trajectory", e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  parseAndCheck(text);
  // The same document with a matching checksum (nlohmann dumps objects with sorted keys).
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object() || !doc.contains("model")) return 0;
  std::string body;
  try {
    body = doc["model"].dump();
  } catch (const nlohmann::json::exception&) {
    return 0;  // strings that are not UTF-8 cannot be dumped: no checksum to make
  }
  char sum[40];
  std::snprintf(sum, sizeof sum, "fnv1a64:%016" PRIx64, kitt::learner::fnv1a64(body));
  doc["checksum"] = sum;
  parseAndCheck(doc.dump());
  return 0;
}
