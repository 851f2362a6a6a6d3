#include "kitt/learner/store.hpp"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <system_error>

#include "kitt/core/check.hpp"

namespace kitt::learner {
namespace {

using core::ConfigError;
namespace fs = std::filesystem;

std::string seqText(uint64_t seq) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%012" PRIu64, seq);
  return buf;
}

// Sequence number at the start of a file name "<seq>-...", or 0.
uint64_t seqOf(const fs::path& p) {
  const std::string n = p.filename().string();
  uint64_t v = 0;
  size_t i = 0;
  for (; i < n.size() && n[i] >= '0' && n[i] <= '9'; ++i) v = v * 10 + static_cast<uint64_t>(n[i] - '0');
  return i > 0 ? v : 0;
}

std::vector<fs::path> listFiles(const fs::path& dir, const std::string& ext) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && e.path().extension() == ext &&
        e.path().filename().string().front() != '.') {
      out.push_back(e.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

const char* kindName(Job::Kind k) {
  switch (k) {
    case Job::Kind::kFit: return "fit";
    case Job::Kind::kReset: return "reset";
    case Job::Kind::kLearn: return "learn";
    case Job::Kind::kPublish: return "publish";
  }
  return "?";
}

}  // namespace

std::string Store::safeName(const std::string& s) {
  std::string out;
  for (const char c : s.substr(0, 100)) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    out += ok ? c : '_';
  }
  if (out.empty() || out.front() == '.') out = "_" + out;
  return out;
}

Store::Store(fs::path root, FaultHook fault) : root_(std::move(root)), fault_(std::move(fault)) {
  for (const char* sub : {"demos", "jobs", "models", "rejected", "reset"}) {
    std::error_code ec;
    fs::create_directories(root_ / sub, ec);
    if (ec) {
      throw ConfigError("--store " + root_.string() + ": cannot create " + sub + " (" +
                        ec.message() + ")");
    }
  }
  // A temporary file left by a crash is never a valid file; remove them.
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(root_, ec)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file() && n.front() == '.' && n.find(".tmp-") != std::string::npos) {
      fs::remove(e.path(), ec);
    }
  }
  for (const char* sub : {"demos", "jobs", "rejected", "reset"}) {
    for (const auto& e : fs::directory_iterator(root_ / sub, ec)) {
      max_sequence_ = std::max(max_sequence_, seqOf(e.path()));
    }
  }
  for (const auto& p : modelPrimitives()) {
    for (const auto& f : listFiles(root_ / "models" / p, ".json")) {
      try {
        max_sequence_ = std::max(max_sequence_, readModelFile(f).last_sequence);
      } catch (const std::exception&) {
        // Reported by newestModel().
      }
    }
  }
}

fs::path Store::saveDemonstration(const Demonstration& demo, uint64_t sequence) {
  const fs::path p = root_ / "demos" / (seqText(sequence) + "-" + safeName(demo.id) + ".json");
  writeFileAtomically(p, formatDemonstrationJson(demo, sequence));
  fault("after-demo-stored");
  return p;
}

void Store::saveRejected(const Demonstration& demo, uint64_t sequence, const std::string& reason) {
  const fs::path p = root_ / "rejected" / (seqText(sequence) + "-" + safeName(demo.id) + ".json");
  writeFileAtomically(p, formatDemonstrationJson(demo, sequence, reason));
}

void Store::saveRejectedBytes(const void* data, size_t size, uint64_t sequence,
                              const std::string& reason) {
  const fs::path base = root_ / "rejected" / (seqText(sequence) + "-undecodable");
  writeFileAtomically(base.string() + ".bin",
                      std::string(static_cast<const char*>(data), size));
  writeFileAtomically(base.string() + ".reason.txt", reason + "\n");
}

void Store::rejectStored(const fs::path& demo_path, const std::string& reason) {
  const fs::path target = root_ / "rejected" / demo_path.filename();
  std::error_code ec;
  fs::rename(demo_path, target, ec);
  writeFileAtomically(target.string() + ".reason.txt", reason + "\n");
}

std::vector<Store::StoredDemo> Store::demonstrations(std::vector<std::string>* problems) {
  std::vector<StoredDemo> out;
  for (const auto& f : listFiles(root_ / "demos", ".json")) {
    try {
      StoredDemo d;
      d.path = f;
      d.demo = parseDemonstrationJson(readFile(f), f.string(), &d.sequence);
      out.push_back(std::move(d));
    } catch (const std::exception& e) {
      if (problems != nullptr) problems->push_back(e.what());
      rejectStored(f, e.what());
    }
  }
  std::sort(out.begin(), out.end(),
            [](const StoredDemo& a, const StoredDemo& b) { return a.sequence < b.sequence; });
  return out;
}

void Store::saveJob(const Job& job) {
  nlohmann::json j{{"kind", kindName(job.kind)},
                   {"sequence", job.sequence},
                   {"primitive", job.primitive},
                   {"eta", job.params.eta},
                   {"states", job.params.states},
                   {"mixtures", job.params.mixtures},
                   {"splice", job.params.splice},
                   {"raw", job.params.raw}};
  writeFileAtomically(root_ / "jobs" /
                          (seqText(job.sequence) + "-" + kindName(job.kind) + "-" +
                           safeName(job.primitive) + ".json"),
                      j.dump() + "\n");
}

void Store::removeJob(const Job& job) {
  std::error_code ec;
  fs::remove(root_ / "jobs" /
                 (seqText(job.sequence) + "-" + kindName(job.kind) + "-" +
                  safeName(job.primitive) + ".json"),
             ec);
}

std::vector<Job> Store::jobs(std::vector<std::string>* problems) {
  std::vector<Job> out;
  for (const auto& f : listFiles(root_ / "jobs", ".json")) {
    try {
      const auto j = nlohmann::json::parse(readFile(f));
      Job job;
      const std::string kind = j.at("kind").get<std::string>();
      if (kind == "fit") {
        job.kind = Job::Kind::kFit;
      } else if (kind == "reset") {
        job.kind = Job::Kind::kReset;
      } else {
        throw ConfigError("unknown job kind '" + kind + "'");
      }
      job.sequence = j.at("sequence").get<uint64_t>();
      job.primitive = j.at("primitive").get<std::string>();
      job.params.eta = j.at("eta").get<double>();
      job.params.states = j.at("states").get<int>();
      job.params.mixtures = j.at("mixtures").get<int>();
      job.params.splice = j.value("splice", true);  // absent in older stores
      job.params.raw = j.value("raw", false);
      out.push_back(job);
    } catch (const std::exception& e) {
      if (problems != nullptr) problems->push_back(f.string() + ": " + e.what());
      std::error_code ec;
      fs::rename(f, root_ / "rejected" / f.filename(), ec);
    }
  }
  return out;
}

void Store::saveModel(const PrimitiveModel& model) {
  const fs::path dir = root_ / "models" / safeName(model.name);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw ConfigError(dir.string() + ": cannot create (" + ec.message() + ")");
  char name[32];
  std::snprintf(name, sizeof name, "v%06d.json", model.version);
  writeModelFile(dir / name, model, [this] { fault("before-model-rename"); });
  fault("after-model-written");
}

std::optional<PrimitiveModel> Store::newestModel(const std::string& primitive,
                                                 std::vector<std::string>* problems) {
  std::vector<fs::path> files = listFiles(root_ / "models" / safeName(primitive), ".json");
  for (auto it = files.rbegin(); it != files.rend(); ++it) {
    try {
      PrimitiveModel m = readModelFile(*it);
      if (m.name != primitive) throw ConfigError(it->string() + ": name '" + m.name + "'");
      return m;
    } catch (const std::exception& e) {
      if (problems != nullptr) problems->push_back(e.what());
      std::error_code ec;
      fs::rename(*it, it->string() + ".corrupt", ec);
    }
  }
  return std::nullopt;
}

std::vector<std::string> Store::modelPrimitives() const {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root_ / "models", ec)) {
    if (e.is_directory()) out.push_back(e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void Store::resetPrimitive(const std::string& primitive, uint64_t sequence) {
  const fs::path target = root_ / "reset" / (seqText(sequence) + "-" + safeName(primitive));
  std::error_code ec;
  fs::create_directories(target / "demos", ec);
  const fs::path models = root_ / "models" / safeName(primitive);
  if (fs::exists(models)) fs::rename(models, target / "models", ec);
  for (const auto& f : listFiles(root_ / "demos", ".json")) {
    if (seqOf(f) >= sequence) continue;
    try {
      const Demonstration d = parseDemonstrationJson(readFile(f), f.string());
      if (d.primitive == primitive) fs::rename(f, target / "demos" / f.filename(), ec);
    } catch (const std::exception&) {
      // Unreadable files are dealt with by demonstrations().
    }
  }
}

void Store::saveParams(const LearnerParams& params) {
  nlohmann::json j{{"eta", params.eta},
                   {"states", params.states},
                   {"mixtures", params.mixtures},
                   {"splice", params.splice},
                   {"raw", params.raw}};
  writeFileAtomically(root_ / "params.json", j.dump() + "\n");
}

LearnerParams Store::loadParams() const {
  LearnerParams p;
  const fs::path f = root_ / "params.json";
  if (!fs::exists(f)) return p;
  try {
    const auto j = nlohmann::json::parse(readFile(f));
    p.eta = j.at("eta").get<double>();
    p.states = j.at("states").get<int>();
    p.mixtures = j.at("mixtures").get<int>();
    p.splice = j.value("splice", true);  // absent in older stores
    p.raw = j.value("raw", false);
  } catch (const std::exception& e) {
    throw ConfigError(f.string() + ": " + e.what());
  }
  return p;
}

}  // namespace kitt::learner
