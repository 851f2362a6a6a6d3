#include "kitt/learner/learner_node.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "kitt/codec/codec.hpp"
#include "kitt/codec/teach_reply.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/core/operator_params.hpp"
#include "kitt/learner/refinement.hpp"

namespace kitt::learner {
namespace {

using core::ConfigError;

constexpr int64_t kStatusPeriodUs = 1'000'000;

// The new model could not be written (disk full, read-only store): the request stays in the
// store and is redone at the next start; it is not the request's fault.
struct ModelWriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::vector<double> toStd(const Vector& v) { return {v.data(), v.data() + v.size()}; }

std::vector<std::vector<double>> columns(const Matrix& m) {
  std::vector<std::vector<double>> out(static_cast<size_t>(m.cols()));
  for (Eigen::Index k = 0; k < m.cols(); ++k) out[static_cast<size_t>(k)] = toStd(m.col(k));
  return out;
}

}  // namespace

kitt::primitive_t toPrimitiveMessage(const PrimitiveModel& model, const Trajectory& reference,
                                     int64_t utime) {
  const HmmModel& h = model.hmm;
  const int L = h.num_states, M = h.num_mixtures, D = h.dim;
  kitt::primitive_t msg;
  msg.utime = utime;
  msg.name = model.name;
  msg.version = model.version;
  for (int i = 0; i < 3; ++i) msg.point_in_link[i] = model.point_in_link[static_cast<size_t>(i)];
  msg.num_states = L;
  msg.num_mixtures = M;
  msg.dim = D;
  msg.num_transitions = L * L;
  msg.priors = toStd(h.priors);
  for (int i = 0; i < L; ++i) {
    for (int j = 0; j < L; ++j) msg.transitions.push_back(h.transitions(i, j));
  }
  msg.num_gaussians = L * M;
  msg.cov_size = D * D;
  for (int i = 0; i < L; ++i) {
    for (int m = 0; m < M; ++m) {
      msg.mixture_weights.push_back(h.mixture_weights(i, m));
      const Gaussian& g = h.components[static_cast<size_t>(h.component(i, m))];
      msg.means.push_back(toStd(g.mean));
      std::vector<double> cov;
      for (int r = 0; r < D; ++r) {
        for (int c = 0; c < D; ++c) cov.push_back(g.covariance(r, c));
      }
      msg.covariances.push_back(cov);
    }
  }
  for (int i = 0; i < L; ++i) {
    const TimeSpaceGaussian& lo = h.local[static_cast<size_t>(i)];
    const TimeSpaceGaussian& ph = h.phase[static_cast<size_t>(i)];
    msg.time_mean.push_back(lo.time_mean);
    msg.time_variance.push_back(lo.time_variance);
    msg.time_space_covariance.push_back(toStd(lo.time_covariance));
    msg.phase_mean.push_back(ph.time_mean);
    msg.phase_variance.push_back(ph.time_variance);
    msg.phase_space_covariance.push_back(toStd(ph.time_covariance));
    msg.phase_space_mean.push_back(toStd(ph.mean));
  }
  msg.state_durations = toStd(h.state_durations);
  msg.state_weights = toStd(h.occupancy);
  msg.duration = reference.t(reference.t.size() - 1);
  msg.log_likelihood = h.log_likelihood;
  msg.generation_method =
      std::string(methodName(model.method)) + (model.reference ? "+reference" : "");
  msg.sample_period = reference.sample_period;
  msg.num_samples = static_cast<int32_t>(reference.t.size());
  msg.position = columns(reference.position);
  msg.velocity = columns(reference.velocity);
  return msg;
}

Demonstration fromMessage(const kitt::demonstration_t& msg) {
  Demonstration d;
  d.id = msg.id;
  d.primitive = msg.primitive;
  d.kind = msg.kind == kitt::demonstration_t::KIND_REFINEMENT ? DemonstrationKind::kRefinement
                                                               : DemonstrationKind::kBatch;
  d.base_version = msg.base_version;
  d.source = msg.source;
  for (int i = 0; i < 3; ++i) d.point_in_link[static_cast<size_t>(i)] = msg.point_in_link[i];
  d.correction_start = msg.correction_start;
  d.sample_period = msg.sample_period;
  d.dim_names = msg.dim_names;
  const int T = std::max(msg.num_samples, 0), D = std::max(msg.num_dims, 0);
  d.t.resize(T);
  d.position.resize(D, T);
  for (int k = 0; k < T; ++k) {
    d.t(k) = msg.t[static_cast<size_t>(k)];
    for (int j = 0; j < D; ++j) {
      d.position(j, k) = msg.position[static_cast<size_t>(k)][static_cast<size_t>(j)];
    }
  }
  return d;
}

LearnerNode::LearnerNode(lcm::LCM& lcm, LearnerNodeConfig config)
    : lcm_(lcm), config_(std::move(config)), store_(config_.store, config_.fault) {
  if (!std::isfinite(config_.sample_period) || !(config_.sample_period > 0.0) ||
      config_.sample_period > 1.0) {
    throw ConfigError("--period " + std::to_string(config_.sample_period) +
                      " s, expected 0 < period <= 1");
  }
  params_ = std::filesystem::exists(store_.root() / "params.json") ? store_.loadParams()
                                                                    : config_.params;
  next_sequence_ = store_.maxSequence() + 1;
  std::vector<std::string> problems;
  const std::vector<Store::StoredDemo> demos = store_.demonstrations(&problems);
  for (const auto& d : demos) {
    known_ids_.insert(d.demo.id);
    ++status_[d.demo.primitive].demonstrations;
    if (d.demo.kind == DemonstrationKind::kBatch) ++status_[d.demo.primitive].batch;
  }
  for (const auto& p : store_.modelPrimitives()) {
    std::vector<std::string> model_problems;
    std::optional<PrimitiveModel> m = store_.newestModel(p, &model_problems);
    for (const auto& e : model_problems) {
      problems.push_back("model " + p + ": " + e + (m ? "; using version " +
                                                             std::to_string(m->version)
                                                       : "; no valid version left"));
    }
    if (m) {
      // LEARNER_STATUS shows the version once it is served (republished by the first polls):
      // a controller that compares it with what it has then never asks for a version that is
      // on its way.
      status_[m->name];
      models_[m->name] = std::move(*m);
    }
  }
  for (const auto& [name, model] : models_) {
    Job publish;
    publish.kind = Job::Kind::kPublish;
    publish.primitive = name;
    jobs_.push_back(publish);
  }
  // The work left over: job files and refinement demonstrations newer than their model.
  std::vector<Job> recovery = store_.jobs(&problems);
  recovery.erase(std::remove_if(recovery.begin(), recovery.end(),
                                [&](const Job& j) {
                                  const auto it = models_.find(j.primitive);
                                  const bool done = j.kind == Job::Kind::kFit &&
                                                    it != models_.end() &&
                                                    it->second.last_sequence >= j.sequence;
                                  if (done) store_.removeJob(j);
                                  return done;
                                }),
                 recovery.end());
  for (const auto& d : demos) {
    if (d.demo.kind != DemonstrationKind::kRefinement) continue;
    const auto it = models_.find(d.demo.primitive);
    if (it != models_.end() && it->second.last_sequence >= d.sequence) continue;
    Job j;
    j.kind = Job::Kind::kLearn;
    j.sequence = d.sequence;
    j.primitive = d.demo.primitive;
    j.demo_path = d.path;
    j.params = params_;
    recovery.push_back(j);
  }
  std::sort(recovery.begin(), recovery.end(),
            [](const Job& a, const Job& b) { return a.sequence < b.sequence; });
  for (const Job& j : recovery) {
    jobs_.push_back(j);
    ++status_[j.primitive].queued;
  }
  if (!recovery.empty()) {
    pending_events_.push_back("resuming " + std::to_string(recovery.size()) +
                              " stored update(s)");
  }
  for (const auto& p : problems) pending_events_.push_back("store: " + p);

  sub_demonstration_ =
      lcm_.subscribe(channels::kDemonstration, &LearnerNode::onDemonstration, this);
  sub_command_ = lcm_.subscribe(channels::kTeachCommand, &LearnerNode::onTeachCommand, this);
  sub_request_ =
      lcm_.subscribe(channels::kPrimitiveRequest, &LearnerNode::onPrimitiveRequest, this);
  // Only the robot's clock is taken from the status (its utime, without decoding the arrays).
  sub_status_ = lcm_.subscribe(config_.status_channel, &LearnerNode::onStatus, this);
  sub_status_->setQueueCapacity(4);
  worker_ = std::thread(&LearnerNode::workerLoop, this);
}

LearnerNode::~LearnerNode() {
  for (lcm::Subscription* sub : {sub_demonstration_, sub_command_, sub_status_, sub_request_}) {
    if (sub != nullptr) lcm_.unsubscribe(sub);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

bool LearnerNode::idle() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return jobs_.empty() && results_.empty() && !busy_ && pending_events_.empty();
}

void LearnerNode::onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  int64_t t = 0;
  if (codec::statusUtime(rbuf->data, rbuf->data_size, t)) robot_utime_ = t;
}

void LearnerNode::onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  // Never let an exception reach LCM's C dispatcher (the next handle() would abort).
  try {
    handleDemonstration(rbuf);
  } catch (const std::exception& e) {
    ++rejected_messages_;
    event("", std::string("DEMONSTRATION not taken: ") + e.what(), true);
  }
}

void LearnerNode::onTeachCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  try {
    handleTeachCommand(rbuf);
  } catch (const std::exception& e) {
    ++rejected_messages_;
    event("", std::string("TEACH_COMMAND not taken: ") + e.what(), true);
  }
}

void LearnerNode::onPrimitiveRequest(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  try {
    kitt::primitive_request_t request;
    if (request.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++rejected_messages_;
      event("", "rejected an undecodable PRIMITIVE_REQUEST", true);
      return;
    }
    // The newest version of every primitive, published again by poll() (generated on the
    // worker, as at start); one queued republication per primitive at a time.
    std::vector<std::string> names;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& entry : status_) {
        // Not a structured binding: clang 14 (the asan stage) cannot capture one in a lambda.
        const std::string& name = entry.first;
        if (entry.second.version <= 0) continue;
        const bool queued = std::any_of(jobs_.begin(), jobs_.end(), [&](const Job& j) {
          return j.kind == Job::Kind::kPublish && j.primitive == name;
        });
        if (queued) continue;
        Job publish;
        publish.kind = Job::Kind::kPublish;
        publish.primitive = name;
        jobs_.push_back(publish);
        names.push_back(name);
      }
    }
    wake_.notify_one();
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
    event("", "republishing " + (list.empty() ? std::string("nothing") : list) + " for " +
                  request.requester + " (" + request.reason + ")",
          false);
  } catch (const std::exception& e) {
    ++rejected_messages_;
    event("", std::string("PRIMITIVE_REQUEST not taken: ") + e.what(), true);
  }
}

void LearnerNode::handleDemonstration(const lcm::ReceiveBuffer* rbuf) {
  const uint64_t seq = next_sequence_++;
  if (demo_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    ++rejected_messages_;
    store_.saveRejectedBytes(rbuf->data, rbuf->data_size, seq, "undecodable demonstration_t");
    event("", "rejected an undecodable DEMONSTRATION (" + std::to_string(rbuf->data_size) +
                  " bytes)", true);
    return;
  }
  Demonstration d = fromMessage(demo_msg_);
  std::string reason;
  if (d.id.empty()) {
    reason = "empty id";
  } else if (demo_msg_.kind != kitt::demonstration_t::KIND_BATCH &&
             demo_msg_.kind != kitt::demonstration_t::KIND_REFINEMENT) {
    reason = "kind " + std::to_string(demo_msg_.kind) + " unknown";
  } else if (known_ids_.count(d.id) != 0) {
    ++rejected_messages_;
    event(d.primitive, "ignored demonstration " + d.id + ": id already stored", false);
    return;
  } else {
    reason = validateDemonstration(d, params_.states);
  }
  if (!reason.empty()) {
    ++rejected_messages_;
    store_.saveRejected(d, seq, reason);
    event(d.primitive, "rejected demonstration " + d.id + " of " + d.primitive + ": " + reason,
          true);
    return;
  }
  const std::filesystem::path path = store_.saveDemonstration(d, seq);
  known_ids_.insert(d.id);
  ++status_[d.primitive].demonstrations;
  if (d.kind == DemonstrationKind::kRefinement) {
    Job j;
    j.kind = Job::Kind::kLearn;
    j.sequence = seq;
    j.primitive = d.primitive;
    j.demo_path = path;
    j.params = params_;
    j.utime = demo_msg_.utime;
    enqueue(j);
    event(d.primitive, "stored refinement " + d.id + " of " + d.primitive, false);
  } else {
    ++status_[d.primitive].batch;
    event(d.primitive, "stored batch demonstration " + d.id + " of " + d.primitive + " (" +
                           std::to_string(status_[d.primitive].demonstrations) + " stored)",
          false);
  }
}

void LearnerNode::handleTeachCommand(const lcm::ReceiveBuffer* rbuf) {
  if (command_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    ++rejected_messages_;
    event("", "rejected an undecodable TEACH_COMMAND", true);
    return;
  }
  const kitt::teach_command_t& c = command_msg_;
  if (c.command != kitt::teach_command_t::FIT && c.command != kitt::teach_command_t::RESET &&
      c.command != kitt::teach_command_t::SET_PARAMS) {
    return;  // commands for the controller (it answers them)
  }
  if (const kitt::teach_reply_t* previous = replies_.find(c)) {
    // A resend of a command already answered: the same reply, no second action.
    ++repeated_commands_;
    lcm_.publish(channels::kTeachReply, previous);
    return;
  }
  Answer answer;
  try {
    answer = takeCommand(c);
  } catch (const std::exception& e) {
    // The store could not keep the request: nothing was done.
    answer = Answer{kitt::teach_reply_t::REFUSED, std::string("not stored: ") + e.what(), {}};
    ++rejected_messages_;
    event(c.primitive, "TEACH_COMMAND not taken: " + answer.reason, true);
  }
  if (answer.result == kitt::teach_reply_t::TAKEN) last_command_sequence_ = c.sequence;
  const kitt::teach_reply_t reply =
      codec::makeReply(c, kReceiver, answer.result, answer.reason, robot_utime_, answer.params);
  replies_.add(c, reply);
  lcm_.publish(channels::kTeachReply, &reply);
}

LearnerNode::Answer LearnerNode::takeCommand(const kitt::teach_command_t& c) {
  const auto refuse = [&](const std::string& why) {
    ++rejected_messages_;
    event(c.primitive, why, true);
    return Answer{kitt::teach_reply_t::REFUSED, why, {}};
  };
  if (c.command == kitt::teach_command_t::FIT || c.command == kitt::teach_command_t::RESET) {
    const bool fit = c.command == kitt::teach_command_t::FIT;
    if (c.primitive.empty()) return refuse(fit ? "FIT without a primitive name"
                                                : "RESET without a primitive name");
    const auto it = status_.find(c.primitive);
    if (fit && (it == status_.end() || it->second.batch == 0)) {
      return refuse("no batch demonstrations of primitive '" + c.primitive + "' stored");
    }
    if (!fit && (it == status_.end() ||
                 (it->second.version == 0 && it->second.demonstrations == 0))) {
      return refuse("unknown primitive '" + c.primitive + "' (no model, no demonstrations)");
    }
    Job j;
    j.kind = fit ? Job::Kind::kFit : Job::Kind::kReset;
    j.sequence = next_sequence_++;
    j.primitive = c.primitive;
    j.params = params_;
    j.utime = c.utime;
    store_.saveJob(j);
    enqueue(j);
    const std::string what = (fit ? "fit " : "reset ") + c.primitive + " queued";
    event(c.primitive, what, false);
    return Answer{kitt::teach_reply_t::TAKEN, what, {}};
  }
  // SET_PARAMS: the learner's names, all or nothing; the others are left to the controller.
  LearnerParams p = params_;
  std::vector<std::string> own;
  const auto n = std::min<size_t>(c.param_names.size(), c.param_values.size());
  for (size_t k = 0; k < n; ++k) {
    const std::string& name = c.param_names[k];
    const double v = c.param_values[k];
    const bool integral = std::isfinite(v) && v == std::floor(v);
    const char* limit = nullptr;
    if (name == "eta") {
      // The range of core/operator_params (the one the operator tools check against).
      static const std::string kEtaLimit = core::operatorParamLimit(*core::findOperatorParam("eta"));
      if (core::checkOperatorParam(name, v).empty()) p.eta = v;
      else limit = kEtaLimit.c_str();
    } else if (name == "states") {
      if (integral && v >= 1.0 && v <= 100.0) p.states = static_cast<int>(v);
      else limit = "an integer 1..100";
    } else if (name == "mixtures") {
      if (integral && v >= 1.0 && v <= 10.0) p.mixtures = static_cast<int>(v);
      else limit = "an integer 1..10";
    } else if (name == "splice") {
      if (v == 0.0 || v == 1.0) p.splice = v == 1.0; else limit = "0 or 1";
    } else if (name == "raw") {
      if (v == 0.0 || v == 1.0) p.raw = v == 1.0; else limit = "0 or 1";
    } else {
      continue;  // a controller parameter, or no one's
    }
    own.push_back(name);
    if (limit != nullptr) {
      Answer refused = refuse("SET_PARAMS " + name + " = " + std::to_string(v) +
                              " rejected: expected " + limit + "; nothing set");
      refused.params = own;
      return refused;
    }
  }
  if (own.empty()) return Answer{kitt::teach_reply_t::IGNORED, "no learner parameter named", {}};
  // Stored first: a parameter the store could not keep does not take effect (a throw here is
  // answered REFUSED by the caller).
  store_.saveParams(p);
  params_ = p;
  const std::string what = "params: eta " + std::to_string(p.eta) + ", states " +
                           std::to_string(p.states) + ", mixtures " + std::to_string(p.mixtures) +
                           ", splice " + (p.splice ? "on" : "off") + (p.raw ? ", raw on" : "");
  event("", what, false);
  return Answer{kitt::teach_reply_t::TAKEN, what, own};
}

void LearnerNode::enqueue(Job job) {
  ++status_[job.primitive].queued;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(std::move(job));
  }
  wake_.notify_one();
}

void LearnerNode::event(const std::string& primitive, const std::string& text, bool error) {
  if (error && !primitive.empty()) {
    ++status_[primitive].errors;
    status_[primitive].last_error = text;
  }
  publishStatus(text);
}

void LearnerNode::publishStatus(const std::string& event_text) {
  kitt::learner_status_t& s = status_msg_;
  s.utime = robot_utime_;
  s.last_command_sequence = last_command_sequence_;
  s.busy = busy_.load();
  s.event = event_text;
  s.primitives.clear();
  for (const auto& [name, st] : status_) {
    kitt::learner_primitive_status_t p;
    p.name = name;
    p.version = st.version;
    p.num_demonstrations = st.demonstrations;
    p.queue_length = st.queued;
    p.last_update_duration = st.last_update_duration;
    p.log_likelihood = st.log_likelihood;
    p.errors = st.errors;
    p.last_error = st.last_error;
    s.primitives.push_back(p);
  }
  s.num_primitives = static_cast<int32_t>(s.primitives.size());
  lcm_.publish(channels::kLearnerStatus, &s);
}

void LearnerNode::poll(int64_t wall_utime) {
  std::deque<Result> done;
  std::deque<std::string> events;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done.swap(results_);
    events.swap(pending_events_);
  }
  for (const auto& e : events) publishStatus(e);
  for (Result& r : done) {
    PrimitiveStatus& st = status_[r.primitive];
    if (r.counts_as_job && st.queued > 0) --st.queued;
    if (r.reset) {
      st = PrimitiveStatus{};
    }
    if (r.model) {
      // The version's own robot-clock time, not the time of publication: the same version
      // carries the same utime however long the update took in wall time.
      const kitt::primitive_t msg = toPrimitiveMessage(*r.model, r.reference, r.model->utime);
      lcm_.publish(channels::kPrimitive, &msg);
      ++published_primitives_;
      st.version = r.model->version;
      st.log_likelihood = r.model->hmm.log_likelihood;
    }
    if (r.counts_as_job) st.last_update_duration = r.duration;
    if (r.error) {
      ++st.errors;
      st.last_error = r.event;
    }
    publishStatus(r.event);
  }
  if (last_status_wall_utime_ < 0 || wall_utime - last_status_wall_utime_ >= kStatusPeriodUs) {
    last_status_wall_utime_ = wall_utime;
    publishStatus("");
  }
}

void LearnerNode::workerLoop() {
  while (true) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
      if (stop_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
      busy_ = true;
    }
    const auto start = std::chrono::steady_clock::now();
    Result r;
    try {
      r = runJob(job);
    } catch (const ModelWriteError& e) {
      r.primitive = job.primitive;
      r.error = true;
      r.event = "update of " + job.primitive + " failed: " + e.what() +
                "; the request stays stored and is redone at the next start";
    } catch (const std::exception& e) {
      r.primitive = job.primitive;
      r.error = true;
      r.event = "update of " + job.primitive + " failed: " + e.what();
      try {
        if (job.kind == Job::Kind::kFit || job.kind == Job::Kind::kReset) store_.removeJob(job);
        if (job.kind == Job::Kind::kLearn) store_.rejectStored(job.demo_path, e.what());
      } catch (const std::exception& e2) {
        r.event += std::string("; ") + e2.what();  // never let it end the worker
      }
    }
    r.duration = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      results_.push_back(std::move(r));
      busy_ = false;
    }
  }
}

LearnerNode::Result LearnerNode::runJob(const Job& job) {
  switch (job.kind) {
    case Job::Kind::kPublish: {
      Result r;
      r.primitive = job.primitive;
      r.counts_as_job = false;
      const auto it = models_.find(job.primitive);
      if (it == models_.end()) {  // reset since the request
        r.event = job.primitive + " not republished: reset";
        return r;
      }
      const PrimitiveModel& m = it->second;
      GenerationRequest request;
      request.method = m.method;
      request.sample_period = config_.sample_period;
      r.reference = m.trajectory(request);
      r.model = m;
      r.event = "loaded " + m.name + " v" + std::to_string(m.version);
      return r;
    }
    case Job::Kind::kReset: {
      store_.resetPrimitive(job.primitive, job.sequence);
      models_.erase(job.primitive);
      store_.removeJob(job);
      Result r;
      r.primitive = job.primitive;
      r.reset = true;
      r.event = "reset " + job.primitive + " (files kept in reset/)";
      return r;
    }
    case Job::Kind::kFit: return fitBatch(job);
    case Job::Kind::kLearn: return learnDemonstration(job);
  }
  return Result{};
}

LearnerNode::Result LearnerNode::fitBatch(const Job& job) {
  std::vector<Demonstration> demos;
  for (auto& d : store_.demonstrations()) {
    if (d.demo.primitive == job.primitive && d.demo.kind == DemonstrationKind::kBatch &&
        d.sequence < job.sequence) {
      demos.push_back(std::move(d.demo));
    }
  }
  if (demos.empty()) {
    throw ConfigError("no batch demonstrations of " + job.primitive + " stored");
  }
  std::vector<Sequence> seqs;
  for (const auto& d : demos) {
    const std::string reason = validateDemonstration(d, job.params.states);
    if (!reason.empty()) throw ConfigError("demonstration " + d.id + ": " + reason);
    if (d.dim_names != demos.front().dim_names || d.position.rows() != demos.front().position.rows()) {
      throw ConfigError("demonstration " + d.id + " has other dimensions than " +
                        demos.front().id);
    }
    seqs.push_back(toSequence(d));
  }
  HmmConfig config;
  config.num_states = job.params.states;
  config.num_mixtures = job.params.mixtures;
  config.end_in_last_state = true;  // point-to-point primitives end at rest at their target
  PrimitiveModel m;
  m.name = job.primitive;
  const auto it = models_.find(job.primitive);
  m.version = (it != models_.end() ? it->second.version : 0) + 1;
  m.dim_names = demos.front().dim_names;
  m.point_in_link = demos.front().point_in_link;
  m.hmm = fit(config, seqs);
  m.origin = "fit";
  for (const auto& d : demos) m.demonstrations.push_back(d.id);
  m.last_sequence = job.sequence;
  m.method = config_.method;
  return finish(std::move(m), job,
                "fit " + job.primitive + " from " + std::to_string(demos.size()) + " demonstrations");
}

LearnerNode::Result LearnerNode::learnDemonstration(const Job& job) {
  uint64_t seq = 0;
  const Demonstration d =
      parseDemonstrationJson(readFile(job.demo_path), job.demo_path.string(), &seq);
  const auto it = models_.find(job.primitive);
  const int states = it != models_.end() ? it->second.hmm.num_states : job.params.states;
  const std::string reason = validateDemonstration(d, states);
  if (!reason.empty()) throw ConfigError("demonstration " + d.id + ": " + reason);
  if (it == models_.end()) {
    // No model yet (e.g. the first elbow correction): the correction teaches the primitive.
    HmmConfig config;
    config.num_states = job.params.states;
    config.num_mixtures = job.params.mixtures;
    config.end_in_last_state = true;
    PrimitiveModel m;
    m.name = job.primitive;
    m.version = 1;
    m.dim_names = d.dim_names;
    m.point_in_link = d.point_in_link;
    m.hmm = fit(config, {toSequence(d)});
    m.origin = "fit";
    m.demonstrations = {d.id};
    m.last_sequence = job.sequence;
    m.method = config_.method;
    return finish(std::move(m), job, "fit " + job.primitive + " from refinement " + d.id);
  }
  const PrimitiveModel& current = it->second;
  if (d.dim_names != current.dim_names || d.position.rows() != current.hmm.dim) {
    throw ConfigError("demonstration " + d.id + " has other dimensions than " + current.name +
                      " v" + std::to_string(current.version));
  }
  RefinementConfig rc;
  rc.eta = job.params.eta;
  rc.splice_reference = job.params.splice;
  rc.raw = job.params.raw;
  rc.method = current.method;
  const Trajectory* executed = current.reference ? &*current.reference : nullptr;
  const Sequence corrected = toSequence(d);
  // Raw refinement of a correction whose start is unknown: found from the execution.
  const double start = rc.raw && !(d.correction_start >= 0.0)
                           ? detectCorrectionStart(current.hmm, corrected, rc.method, executed)
                           : d.correction_start;
  const RefinementResult r = refine(current.hmm, corrected, start, rc, executed);
  PrimitiveModel m = current;
  m.version = current.version + 1;
  m.hmm = r.model;
  m.origin = "refine";
  m.eta = rc.eta;
  m.correction_start = start;
  m.demonstrations.push_back(d.id);
  m.last_sequence = job.sequence;
  // Raw: the reference is the refined model's own generation.
  if (rc.raw) {
    m.reference.reset();
  } else {
    m.reference = r.reference;
  }
  std::string what = "refined " + job.primitive + " v" + std::to_string(current.version) +
                     " with " + d.id + " (eta " + std::to_string(rc.eta) + (rc.raw ? ", raw" : "") + ")";
  if (d.base_version != current.version) {
    what += "; its base_version " + std::to_string(d.base_version) + " is not the newest";
  }
  return finish(std::move(m), job, what);
}

LearnerNode::Result LearnerNode::finish(PrimitiveModel model, const Job& job,
                                        const std::string& what) {
  model.utime = job.utime;
  try {
    store_.saveModel(model);
  } catch (const std::exception& e) {
    throw ModelWriteError(e.what());
  }
  if (job.kind == Job::Kind::kFit) store_.removeJob(job);
  Result r;
  r.primitive = model.name;
  GenerationRequest request;
  request.method = model.method;
  request.sample_period = config_.sample_period;
  r.reference = model.trajectory(request);
  r.event = what + " -> v" + std::to_string(model.version);
  models_[model.name] = model;
  r.model = std::move(model);
  return r;
}

}  // namespace kitt::learner
