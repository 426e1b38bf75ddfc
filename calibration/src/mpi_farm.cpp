#include "drumlab/calibration/mpi_farm.h"

#include <chrono>
#include <cmath>
#include <map>
#include <cstdlib>
#include <deque>
#include <string>

#include <nlohmann/json.hpp>

#include "drumlab/core/errors.h"
#include "internal.h"

#ifdef DRUMLAB_WITH_MPI
#include <mpi.h>
#endif

namespace drumlab::calibration {

bool LaunchedUnderMpi() {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"}) {
    if (const char* v = std::getenv(var); v != nullptr && std::atoi(v) > 1) return true;
  }
  return false;
}

int LauncherRank() {
  for (const char* var : {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"}) {
    if (const char* v = std::getenv(var); v != nullptr) return std::atoi(v);
  }
  return 0;
}

#ifndef DRUMLAB_WITH_MPI

bool MpiAvailable() { return false; }
MpiFarm::MpiFarm() { throw UsageError("this drumlab was built without MPI (configure with DRUMLAB_WITH_MPI=ON)"); }
MpiFarm::~MpiFarm() = default;
void MpiFarm::Serve(const Problem&) {}
std::vector<std::vector<TaskOutcome>> MpiFarm::RunTasks(const Problem&, const std::vector<std::vector<double>>&) {
  return {};
}
void MpiFarm::StopWorkers() {}

#else

namespace {

constexpr int kTagTask = 1;
constexpr int kTagResult = 2;
constexpr int kTagStop = 3;

void SendString(const std::string& s, int dest, int tag) {
  MPI_Send(s.data(), static_cast<int>(s.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD);
}

std::string ReceiveString(int source, int tag, MPI_Status* status) {
  MPI_Status probe;
  MPI_Probe(source, tag, MPI_COMM_WORLD, &probe);
  int count = 0;
  MPI_Get_count(&probe, MPI_CHAR, &count);
  std::string s(static_cast<std::size_t>(count), '\0');
  MPI_Recv(s.data(), count, MPI_CHAR, probe.MPI_SOURCE, probe.MPI_TAG, MPI_COMM_WORLD, status);
  return s;
}

}  // namespace

bool MpiAvailable() { return true; }

MpiFarm::MpiFarm() {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiFarm::~MpiFarm() {
  if (rank_ == 0) StopWorkers();
  int finalised = 0;
  MPI_Finalized(&finalised);
  if (!finalised) MPI_Finalize();
}

void MpiFarm::StopWorkers() {
  if (stopped_ || rank_ != 0) return;
  stopped_ = true;
  for (int r = 1; r < size_; ++r) SendString("", r, kTagStop);
}

void MpiFarm::Serve(const Problem& problem) {
  while (true) {
    MPI_Status probe;
    MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &probe);
    MPI_Status status;
    const std::string msg = ReceiveString(0, probe.MPI_TAG, &status);
    if (probe.MPI_TAG == kTagStop) return;
    const nlohmann::json task = nlohmann::json::parse(msg);
    const std::vector<double> x = task.at("x").get<std::vector<double>>();
    const int c = task.at("c").get<int>();
    nlohmann::json out;
    out["id"] = task.at("id");
    const auto start = std::chrono::steady_clock::now();
    try {
      const ConditionResponse r = problem.model->Evaluate(problem.Theta(x), problem.data.at(c).condition, problem.effects);
      if (const std::string why = r.Validate(problem.data.at(c).condition); !why.empty()) throw RuntimeFailure(why);
      out["ok"] = true;
      out["response"] = ResponseToJson(r);  // the log's form: packings and the heat source's variance too
    } catch (const SimulationFailure& e) {
      out["ok"] = false;
      out["error"] = e.what();
      out["simulation_failure"] = true;
    } catch (const std::exception& e) {
      out["ok"] = false;
      out["error"] = e.what();
    }
    out["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    SendString(out.dump(), 0, kTagResult);
  }
}

std::vector<std::vector<TaskOutcome>> MpiFarm::RunTasks(const Problem& problem,
                                                        const std::vector<std::vector<double>>& points) {
  if (rank_ != 0) throw UsageError("MpiFarm::RunTasks is for rank 0");
  const std::size_t nc = problem.data.size();
  std::deque<std::pair<std::size_t, std::size_t>> queue;
  for (std::size_t p = 0; p < points.size(); ++p) {
    for (std::size_t c = 0; c < nc; ++c) queue.emplace_back(p, c);
  }
  std::vector<std::vector<TaskOutcome>> outcomes(points.size(), std::vector<TaskOutcome>(nc));
  auto send = [&](int worker) {
    const auto [p, c] = queue.front();
    queue.pop_front();
    nlohmann::json task{{"id", p * nc + c}, {"x", points[p]}, {"c", c}};
    SendString(task.dump(), worker, kTagTask);
  };
  int busy = 0;
  for (int w = 1; w < size_ && !queue.empty(); ++w, ++busy) send(w);
  while (busy > 0) {
    MPI_Status status;
    const nlohmann::json r = nlohmann::json::parse(ReceiveString(MPI_ANY_SOURCE, kTagResult, &status));
    --busy;
    const std::size_t id = r.at("id").get<std::size_t>(), p = id / nc, c = id % nc;
    TaskOutcome& o = outcomes.at(p).at(c);
    o.wall_s = r.value("wall_s", 0.0);
    o.ok = r.at("ok").get<bool>();
    if (o.ok) {
      o.response = ResponseFromJson(r.at("response"), problem.data[c].condition);
    } else {
      o.error = r.value("error", std::string("failed"));
      o.simulation_failure = r.value("simulation_failure", false);
    }
    if (!queue.empty()) {
      send(status.MPI_SOURCE);
      ++busy;
    }
  }
  return outcomes;
}

#endif

}  // namespace drumlab::calibration
