// The DEM engine's step: the step's phases (half kick and drift, neighbour update, particle-particle
// contacts, wall contacts with the second half kick and the checks), instantiated for the contact
// model chosen, and the bookkeeping that keeps the threads of a step together.
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "dem_walls.h"

namespace drumlab::solver {

using contact::ContactConst;
using internal::kRatioGuard;
using internal::PhaseMarks;
using internal::RotateZ;
using internal::YieldingBarrier;

// The step's phases and the normal model's elastic terms instantiated for the resolved model.
void DemEngine::Impl::SelectPhases() {
  contact::WithContactModel(model, [&]<class Model>() {
    pair_forces[0] = &Impl::PairForces<Model, false>;
    pair_forces[1] = &Impl::PairForces<Model, true>;
    walls_kick_checks[0] = &Impl::WallsKickChecks<Model, false>;
    walls_kick_checks[1] = &Impl::WallsKickChecks<Model, true>;
    elastic_force = &Model::Normal::ElasticForce;
    elastic_energy = &Model::Normal::ElasticEnergy;
  });
}

void DemEngine::Impl::PrepareUniform() {
  uniform = !s.x.empty();
  for (std::size_t i = 1; i < s.x.size() && uniform; ++i)
    uniform = s.radius[i] == s.radius[0] && s.material[i] == s.material[0] && s.mass[i] == s.mass[0];
  if (uniform) {
    uniform_r_eff = s.radius[0] * s.radius[0] / (s.radius[0] + s.radius[0]);
    uniform_m_eff = s.mass[0] * s.mass[0] / (s.mass[0] + s.mass[0]);
    uniform_sqrt_r_eff = std::sqrt(uniform_r_eff);
  }
}

// Lists, buffers, constants and the first checkpoint before the step loop.
void DemEngine::Impl::PrepareStep(std::int64_t steps) {
  EnsureBuffers();
  if (!neighbours_valid) {
    max_radius = 0.0;
    for (double r : s.radius) max_radius = std::max(max_radius, r);
    BuildMeshGrid();
    BuildNeighbours(s.wall_angle_rad);  // splits the work for the new list
  } else {
    SplitStepWork(threads_used);  // a state set since the last Step, or another thread count
  }
  PrepareUniform();
  pair_phase = pair_forces[uniform ? 1 : 0];
  walls_phase = walls_kick_checks[has_mesh ? 1 : 0];
  const std::size_t np = n();
  const double half = 0.5 * opt.time_step_s;
  inv_mass.resize(np);
  inv_inertia.resize(np);
  half_dt_inv_mass.resize(np);
  half_dt_inv_inertia.resize(np);
  for (std::size_t i = 0; i < np; ++i) {
    inv_mass[i] = 1.0 / s.mass[i];
    inv_inertia[i] = 1.0 / s.inertia[i];
    half_dt_inv_mass[i] = half / s.mass[i];
    half_dt_inv_inertia[i] = half / s.inertia[i];
  }
  if (!checkpoint_valid) {
    CopyInParticleOrder(checkpoint);
    checkpoint_valid = true;
  }
  cst.dt = opt.time_step_s;
  cst.half = half;
  cst.g = opt.gravity_m_s2;
  cst.omega = s.wall_omega_rad_s;
  cst.wall_spin = {0.0, 0.0, opt.wall_rotation_in_rolling ? s.wall_omega_rad_s : 0.0};
  cst.nw = static_cast<int>(walls.size());
  cst.contain = opt.contain_radius_m > 0;
  cst.half_skin2 = 0.25 * opt.skin_m * opt.skin_m;
  cst.threads = threads_used;
  run = {};
  run.steps = steps;
  run.first_step = s.step;
  run.start_wall = omp_get_wtime();
  run.neighbour_before = timings.neighbour_s;
  frames.resize(cst.threads);
  scratch.resize(cst.threads);
  for (auto& q : scalars) q = {};
}

DemEngine::Impl::StepThread DemEngine::Impl::ThreadContext(int tid, YieldingBarrier* barrier, PhaseMarks* marks) {
  StepThread th;
  th.tid = tid;
  th.buf = &buffers[tid];
  th.wf = &frames[tid];
  th.scratch = &scratch[tid];
  th.barrier = barrier;
  th.marks = marks;
  return th;
}

// Adds the per-thread scalars of step k to the state; master only.
void DemEngine::Impl::BookStep(std::int64_t k, double angle) {
  for (int t = 0; t < cst.threads; ++t) {
    const ThreadScalars& q = Scalars(k, t);
    for (int idx = 0; idx < kMechanisms * kPartners; ++idx) s.dissipated_total_J[idx] += q.dissipated[idx];
    for (int mech = 0; mech < kMechanisms; ++mech) s.wall_share_J[mech] += q.wall_share[mech];
    s.input_work_J += q.input_work;
    s.max_overlap_ratio = std::max(s.max_overlap_ratio, q.max_ratio);
    s.max_wall_overlap_ratio = std::max(s.max_wall_overlap_ratio, q.max_ratio_wall);
  }
  ++s.step;
  s.time_s = static_cast<double>(s.step) * cst.dt;
  s.wall_angle_rad = angle;
  run.completed = k + 1;
}

// True when step k failed a check; the same answer on every thread.
bool DemEngine::Impl::StepFailed(std::int64_t k) {
  for (int t = 0; t < cst.threads; ++t) {
    const ThreadScalars& q = Scalars(k, t);
    if (q.fail_particle >= 0 || q.max_ratio > opt.max_overlap_ratio || q.max_ratio_wall > opt.max_wall_overlap_ratio)
      return true;
  }
  return false;
}

// Every checkpoint_every_steps: all threads stop, the master books step k - 1 and copies the
// state when it passed the checks.
void DemEngine::Impl::CheckpointIfDue(StepThread& th, std::int64_t k, double prev_angle) {
  const std::int64_t every = opt.checkpoint_every_steps;
  if (k == 0 || every <= 0 || (run.first_step + k) % every != 0) return;
  th.barrier->Wait();
  if (th.tid == 0 && !StepFailed(k - 1)) {
    BookStep(k - 1, prev_angle);
    CopyInParticleOrder(checkpoint);
  }
  th.barrier->Wait();
}

// Phase A: first half kick and drift (velocity Verlet), and the end-of-step velocity estimate
// the damping and friction see; the thread's own particles, as in phase C.
template <bool kMesh>
void DemEngine::Impl::KickDrift(StepThread& th) {
  const double dt = cst.dt, half = cst.half;
  const WallFrame& wf = *th.wf;
  double max_disp2 = 0.0;
  const std::size_t i1 = part_start[th.tid + 1];
  for (std::size_t i = part_start[th.tid]; i < i1; ++i) {
    const Vec3 a = inv_mass[i] * s.f[i];
    const Vec3 al = inv_inertia[i] * s.t[i];
    s.v[i] += half * a;
    s.w[i] += half * al;
    s.x[i] += dt * s.v[i];
    vp[i] = s.v[i] + half * a;  // estimate of the end-of-step velocity
    wp[i] = s.w[i] + half * al;
    max_disp2 = std::max(max_disp2, Norm2(s.x[i] - s.x_ref[i]));
    if constexpr (kMesh)
      max_disp2 = std::max(max_disp2, Norm2(RotateZ(s.x[i], wf.cos_a, -wf.sin_a) - s.x_ref_wall[i]));
  }
  th.sc->max_disp2 = max_disp2;
}
void DemEngine::Impl::HalfKickAndDrift(StepThread& th, double angle) {
  PrepareWalls(angle, *th.wf);
  if (has_mesh) {
    KickDrift<true>(th);
  } else {
    KickDrift<false>(th);
  }
}

// Rebuilds the neighbour lists when some particle moved more than half the skin since the last
// build (every thread sees the same displacements, so all take the same branch).
void DemEngine::Impl::UpdateNeighboursIfMoved(StepThread& th, std::int64_t k, double angle) {
  double worst = 0.0;
  for (int t = 0; t < cst.threads; ++t) worst = std::max(worst, Scalars(k, t).max_disp2);
  if (worst <= cst.half_skin2) return;
  const double ta = th.tid == 0 ? omp_get_wtime() : 0.0;
  BuildNeighbours(th.tid, cst.threads, cst.threads > 1 ? th.barrier : nullptr, angle);
  th.barrier->Wait();
  if (th.tid == 0) timings.neighbour_s += omp_get_wtime() - ta;
}

// Phase B: the contacts of the thread's pairs into its buffer.
template <class Model, bool kUniform>
void DemEngine::Impl::PairForces(StepThread& th) {
  ThreadForces& buf = *th.buf;
  ThreadScalars sc = *th.sc;  // a local the buffer writes cannot alias; stored back at the end
  const double dt = cst.dt;
  constexpr int kSlide = HeatIndex(Mechanism::kSliding, Partner::kParticleParticle);
  constexpr int kRoll = HeatIndex(Mechanism::kRolling, Partner::kParticleParticle);
  constexpr int kVis = HeatIndex(Mechanism::kViscous, Partner::kParticleParticle);
  [[maybe_unused]] const ContactConst* uniform_const =
      kUniform ? &pp_const[s.material[0] * nm + s.material[0]] : nullptr;
  auto pair_const = [&](std::int32_t i, std::int32_t j) -> const ContactConst& {
    if constexpr (kUniform) return *uniform_const;
    return pp_const[s.material[i] * nm + s.material[j]];
  };
  const Model law = contact::MakeContactModel<Model>(model.parameters);
  const std::size_t p1 = pair_start[th.tid + 1];
  for (std::size_t p = pair_start[th.tid]; p < p1; ++p) {
    ContactHistory& h = s.pair_history[p];
    const std::int32_t i = s.pair_i[p], j = s.pair_j[p];
    const Vec3 d = s.x[j] - s.x[i];
    const double dist2 = Norm2(d);
    const double rsum = s.radius[i] + s.radius[j];
    if (dist2 >= rsum * rsum) {
      if (h.overlap_m > 0.0) {
        // The contact opened: the energy left in the tangential spring is lost (friction).
        const double q = h.tangential_energy_J;
        const double si = pair_const(i, j).share_i;
        sc.dissipated[kSlide] += q;
        buf.acc[i].heat[0] += si * q;
        buf.acc[j].heat[0] += (1.0 - si) * q;
        h = {};
      }
      continue;
    }
    const double dist = std::sqrt(dist2);
    const Vec3 nrm = (1.0 / dist) * d;
    const double delta = rsum - dist;
    const double ri = s.radius[i], rj = s.radius[j];
    // The overlap check divides only when the overlap may be the thread's largest so far: the
    // bound below the division's rounding keeps the maximum bit for bit.
    const double r_min = std::min(ri, rj);
    if (delta > kRatioGuard * (sc.max_ratio * r_min)) {
      const double ratio = delta / r_min;
      if (ratio > sc.max_ratio) {
        sc.max_ratio = ratio;
        sc.max_ratio_particle = i;
      }
    }
    const double ai = ri - 0.5 * delta, aj = rj - 0.5 * delta;
    const Vec3 vrel = vp[i] - vp[j] + Cross(ai * wp[i] + aj * wp[j], nrm);
    double r_eff, m_eff, sqrt_r_eff;
    if constexpr (kUniform) {
      r_eff = uniform_r_eff;
      m_eff = uniform_m_eff;
      sqrt_r_eff = uniform_sqrt_r_eff;
    } else {
      r_eff = ri * rj / rsum;
      m_eff = s.mass[i] * s.mass[j] / (s.mass[i] + s.mass[j]);
      sqrt_r_eff = std::sqrt(r_eff);
    }
    const ContactConst& c = pair_const(i, j);
    const contact::ContactForce o = law.Force(c, sqrt_r_eff, m_eff, delta, nrm, vrel, dt, h);
    PairAccumulator& acc_i = buf.acc[i];
    PairAccumulator& acc_j = buf.acc[j];
    acc_i.f += o.force;
    acc_j.f -= o.force;
    const Vec3 tq = Cross(nrm, o.ft);
    acc_i.t += ai * tq;
    acc_j.t += aj * tq;
    // Rolling: the torque that stops the relative rotation in a step has the reduced inertia.
    contact::RollingResult roll;
    if (law.Roll(c, law.lever.Pair(ri, rj, r_eff), o, wp[i] - wp[j], dt, dt * (inv_inertia[i] + inv_inertia[j]),
                 &roll)) {
      acc_i.t -= roll.torque;
      acc_j.t += roll.torque;
    }
    const double d_roll = roll.d_roll;
    sc.dissipated[kSlide] += o.d_slide;
    sc.dissipated[kRoll] += d_roll;
    sc.dissipated[kVis] += o.d_vis;
    const double si = c.share_i, sj = 1.0 - c.share_i;
    acc_i.heat[0] += si * o.d_slide;
    acc_j.heat[0] += sj * o.d_slide;
    acc_i.heat[1] += si * d_roll;
    acc_j.heat[1] += sj * d_roll;
    acc_i.heat[2] += si * o.d_vis;
    acc_j.heat[2] += sj * o.d_vis;
  }
  *th.sc = sc;
}

// Sums particle i's pair forces, torques and heat over the buffers of threads [from, to] (the
// threads whose pairs reach it) and clears them.
void DemEngine::Impl::GatherPairForces(std::size_t i, int from, int to, Vec3& f, Vec3& t, double& dissipated) {
  double heat[kMechanisms];
  for (int mech = 0; mech < kMechanisms; ++mech)
    heat[mech] = s.heat_J[HeatIndex(static_cast<Mechanism>(mech), Partner::kParticleParticle)][i];
  for (int b = from; b <= to; ++b) {
    PairAccumulator& a = buffers[b].acc[i];
    f += a.f;
    t += a.t;
    a.f = {};
    a.t = {};
    for (int mech = 0; mech < kMechanisms; ++mech) {
      const double q = a.heat[mech];
      if (q != 0.0) {
        heat[mech] += q;
        dissipated += q;
        a.heat[mech] = 0.0;
      }
    }
  }
  for (int mech = 0; mech < kMechanisms; ++mech)
    s.heat_J[HeatIndex(static_cast<Mechanism>(mech), Partner::kParticleParticle)][i] = heat[mech];
}

void DemEngine::Impl::SecondHalfKick(std::size_t i, Vec3 f, Vec3 t) {
  s.f[i] = f;
  s.t[i] = t;
  s.v[i] += half_dt_inv_mass[i] * f;
  s.w[i] += half_dt_inv_inertia[i] * t;
}

// NaN and containment checks of particle i (overlaps are checked where they are computed).
[[gnu::always_inline]] inline void DemEngine::Impl::CheckParticle(ThreadScalars& sc, std::size_t i) const {
  if (sc.fail_particle >= 0) return;
  const Vec3 x = s.x[i];
  const double ri = s.radius[i];
  if (!std::isfinite(x.x + x.y + x.z + s.v[i].x + s.v[i].y + s.v[i].z + s.w[i].x + s.w[i].y + s.w[i].z)) {
    sc.fail_particle = static_cast<int>(i);
    sc.fail_cause = BlowUpCause::kNotFinite;
  } else if (cst.contain) {
    const double rr = opt.contain_radius_m + ri;
    if (x.x * x.x + x.y * x.y > rr * rr || x.z < opt.contain_z_min_m - ri || x.z > opt.contain_z_max_m + ri) {
      sc.fail_particle = static_cast<int>(i);
      sc.fail_cause = BlowUpCause::kLeftDrum;
    }
  }
}

// Phase C, per particle of the thread: the pair forces of the buffers, the wall contacts, the
// second half kick and the checks. No barrier before it: the particles only this thread's pairs
// reach come first; those that lower threads' pairs reach wait for their pair phase (step k's
// mark), and come last, so that phase A of the next step, which follows without a barrier and
// moves them, starts only when no pair phase still reads them. The thread's scalars and the
// particle's dissipated energy are held in locals, which the per-particle arrays written here
// cannot alias.
template <class Model, bool kMesh>
void DemEngine::Impl::WallsKickChecks(StepThread& th, std::int64_t k) {
  ThreadScalars sc = *th.sc;
  const Model law = contact::MakeContactModel<Model>(model.parameters);
  const std::size_t begin = part_start[th.tid], end = part_start[th.tid + 1];
  const std::size_t first_shared = shared_start[th.tid], own = end - begin - (shared_start[th.tid + 1] - first_shared);
  std::size_t i = begin;
  for (std::size_t q = 0; q < end - begin; ++q, ++i) {
    int from = th.tid;
    if (q < own) {
      while (shared[i] != 0) ++i;  // own particles are found before `end`: `own` counts them
    } else {
      if (q == own) th.marks->WaitBelow(th.tid, k);
      i = static_cast<std::size_t>(shared_index[first_shared + (q - own)]);
      from = 0;
    }
    Vec3 f = s.mass[i] * cst.g;
    Vec3 t{};
    double dissipated = s.dissipated_J[i];
    GatherPairForces(i, from, th.tid, f, t, dissipated);
    if (cst.nw > 0) WallContacts<Model, kMesh>(law, th, sc, i, f, t, dissipated);
    s.dissipated_J[i] = dissipated;
    SecondHalfKick(i, f, t);
    CheckParticle(sc, i);
  }
  *th.sc = sc;
}

// After the loop: the last step (or the failing one) is checked and booked; master only.
void DemEngine::Impl::BookLastStep(double angle, double prev_angle) {
  const std::int64_t steps = run.steps;
  const std::int64_t last = run.failed_step >= 0 ? run.failed_step : steps - 1;
  if (run.failed_step < 0 && StepFailed(last)) run.failed_step = last;
  if (run.completed <= last)
    BookStep(last, run.failed_step >= 0 && run.failed_step < steps - 1 ? prev_angle : angle);
  run.failure = run.failed_step >= 0;
}

void DemEngine::Impl::FinishTimings() {
  timings.total_s += omp_get_wtime() - run.start_wall;
  // The master's phase-A window contains the rebuilds done in it.
  timings.integrate_s -= timings.neighbour_s - run.neighbour_before;
}

// One step is: checkpoint (when due), half kick and drift, neighbour update, particle-particle
// contacts, then per particle the wall contacts, the second half kick and the checks. The heat of
// every contact goes to the per-particle ledgers inside the contact phases (the thermal hook).
// Threads keep in step with one barrier per step (after the drift: the pairs read every position)
// and the pair phase's marks (phase C); the checks and the bookkeeping of a step are read during
// the next, so a failing step is found one step late and the state is the failing one.
void DemEngine::Step(std::int64_t steps) {
  Impl& m = *impl_;
  if (steps <= 0 || m.n() == 0) return;
  m.EnterStepOrder();
  m.PrepareStep(steps);
  YieldingBarrier barrier(m.cst.threads);
  PhaseMarks marks(m.cst.threads);

#pragma omp parallel num_threads(m.cst.threads)
  {
    Impl::StepThread th = m.ThreadContext(omp_get_thread_num(), &barrier, &marks);
    double angle = m.s.wall_angle_rad;
    double prev_angle = angle;
    for (std::int64_t k = 0; k < steps; ++k) {
      th.sc = &m.Scalars(k, th.tid);
      *th.sc = {};
      m.CheckpointIfDue(th, k, prev_angle);
      th.StartLap();
      prev_angle = angle;
      angle += m.cst.omega * m.cst.dt;
      m.HalfKickAndDrift(th, angle);
      barrier.Wait();
      // Everybody sees the previous step's checks and the displacements: same decisions.
      if (k > 0 && m.StepFailed(k - 1)) {
        if (th.tid == 0) m.run.failed_step = k - 1;
        break;
      }
      if (th.tid == 0 && k > 0 && m.run.completed < k) m.BookStep(k - 1, prev_angle);
      m.UpdateNeighboursIfMoved(th, k, angle);
      th.Lap(&m.timings.integrate_s);
      (m.*m.pair_phase)(th);
      marks.Publish(th.tid, k);
      th.Lap(&m.timings.pair_s);
      (m.*m.walls_phase)(th, k);
      th.Lap(&m.timings.particle_s);
    }
#pragma omp barrier
#pragma omp single
    m.BookLastStep(angle, prev_angle);
  }
  m.FinishTimings();
  m.LeaveStepOrder();
  if (m.run.failure) m.ThrowBlowUp();
}

}  // namespace drumlab::solver
