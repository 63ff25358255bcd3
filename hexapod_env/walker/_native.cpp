// The walker's compiled loop: MuJoCo's physics steps of a walk, with eq. (12)'s energy meter
// and the per-step state check, run in C++ between the solve steps that Python answers.
//
// A NativeLoop owns a copy of the walker's mjModel (from the MJB bytes the Python bindings
// write) and an mjData of its own. Each run() takes the walk's state from the walker's MjData
// (mj_setState of the integration state), steps it, and hands the walker what the Python
// loop (hexapod_env/walker/loop.py, Walker._step, the reference) would have left: the
// metered energy, the status counts, the block position, the slip and tracking samples, and
// the integration state before the last step, from which the walker replays that one step in
// its own MjData. Every step follows Walker._step exactly; the tests compare the two walks.
//
// The solve steps call back into Python (the walker's fast solve step, a numba kernel): after
// mj_step1 the loop writes what that kernel reads of this mjData into the solve state (an
// arena of the walker's: hexapod_env.walker.fast.STATE_ROWS), and the kernel writes ctrl
// through its view below; a step the callback does not answer is handed back undone, and the
// walker runs it in Python.
//
// After a fast solve step the walker may open a window (arm()): the span of time over which
// the plan's stance mask stays the block's and its phase stays the one sampled. Inside it the
// loop answers the solve steps itself, as the walker would: the held steps, and the solves,
// by calling the fast step's kernel with the arguments the walker gave (the same kernel, the
// same arrays, so the same bits), alternating the active-set buffers as the walker does. What
// the walker keeps of each accepted solve (the new active set, the torque to hold, the last
// sample's time) it takes from window() when it next runs. The window closes at each call
// back and at the end of a run; a solve the kernel refuses goes to the walker, told so.

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

namespace nb = nanobind;

namespace {

using Vec = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mat = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Mask = nb::ndarray<bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using View = nb::ndarray<nb::numpy, double>;
using Ints = nb::ndarray<int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Warnings = nb::ndarray<int, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Bytes = nb::ndarray<uint8_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Table = nb::ndarray<int64_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

constexpr int kJoints = 18;
constexpr int kModulation = 11;  // hexapod_env.planner.offsets.MODULATION_SIZE
constexpr int kLegs = 6;
constexpr int kStateSpec = mjSTATE_INTEGRATION;
// Codes of state_check (hexapod_env/walker/config.py: DIVERGED, FELL, WARNED).
constexpr int kDiverged = 1, kFell = 2, kWarned = 3;
constexpr int kBadStateWarnings[] = {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC};
// How a run ended.
constexpr int kDone = 0, kEvent = 1, kHandBack = 2;
// The walker's answers at a step whose stance the loop does not know (kHandBack too).
constexpr int kSolved = 3, kHeld = 4, kSolvedInPython = 5;

// ---------------------------------------------------------------- fatal MuJoCo errors
// While a loop calls MuJoCo, its fatal errors throw this (MuJoCo's library carries unwind
// tables), through the legacy error hook mju_user_error that MuJoCo's default log handler
// calls. The hook is process-wide: the first scope to open installs the handler and the
// last to close puts back the one it found (the Python bindings' own calls set a
// thread-local handler of their own). A process whose code replaces MuJoCo's default log
// handler (mju_setLogHandler) bypasses the hook: a fatal error then ends the process.
struct MujocoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void throw_mujoco_error(const char* message) { throw MujocoError(message); }

class ErrorScope {
 public:
  ErrorScope() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (open_++ == 0) {
      previous_ = mju_user_error;
      mju_user_error = throw_mujoco_error;
    }
  }
  ~ErrorScope() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--open_ == 0) mju_user_error = previous_;
  }
  ErrorScope(const ErrorScope&) = delete;
  ErrorScope& operator=(const ErrorScope&) = delete;

 private:
  static inline std::mutex mutex_;
  static inline int open_ = 0;
  static inline void (*previous_)(const char*) = nullptr;
};

// ------------------------------------------------- the kernels of the reference, in C++
// Each repeats its numba kernel operation for operation, so that the two give the same bits.

// np.maximum of two floats: NaN if either is.
double maximum(double a, double b) {
  if (std::isnan(a)) return a;
  if (std::isnan(b)) return b;
  return a > b ? a : b;
}

// hexapod_env.energy.power_terms for one joint: eq. (13)'s summand [W].
double power_term(double c, double r, double regen, double omega, double tau) {
  double x = c * omega * tau;
  return maximum(x, regen * x) + r * tau * tau;
}

// hexapod_env.energy.total_power: the sum over the joints in NumPy's pairwise order.
double total_power(const double* c, const double* r, const double* regen, const double* omega,
                   const double* tau, int n) {
  if (n < 8) {
    double total = 0.0;
    for (int j = 0; j < n; ++j) total += power_term(c[j], r[j], regen[j], omega[j], tau[j]);
    return total;
  }
  double part[8];
  for (int j = 0; j < 8; ++j) part[j] = power_term(c[j], r[j], regen[j], omega[j], tau[j]);
  int i = 8;
  while (i < n - n % 8) {
    for (int j = 0; j < 8; ++j) {
      part[j] += power_term(c[i + j], r[i + j], regen[i + j], omega[i + j], tau[i + j]);
    }
    i += 8;
  }
  double total = (part[0] + part[1]) + (part[2] + part[3]);
  total += (part[4] + part[5]) + (part[6] + part[7]);
  for (; i < n; ++i) total += power_term(c[i], r[i], regen[i], omega[i], tau[i]);
  return total;
}

// hexapod_env.walker.config.ground_height: height [m] and rise [-] of the profile at x [m].
void ground_height(const std::vector<double>& ground, double x, double* z, double* rise) {
  int n = static_cast<int>(ground.size() / 2);
  *rise = 0.0;
  if (n == 0 || x < ground[0]) {
    *z = n ? ground[1] : 0.0;
    return;
  }
  for (int i = 1; i < n; ++i) {
    if (x < ground[2 * i]) {
      double x0 = ground[2 * i - 2], z0 = ground[2 * i - 1];
      double x1 = ground[2 * i], z1 = ground[2 * i + 1];
      *rise = (z1 - z0) / (x1 - x0);
      *z = z0 + *rise * (x - x0);
      return;
    }
  }
  *z = ground[2 * n - 1];
}

// Python's max(a, b) for floats: a unless b is greater.
double py_max(double a, double b) { return b > a ? b : a; }

}  // namespace

// A flag set for the lifetime of a scope (cleared however the scope ends).
class Flag {
 public:
  explicit Flag(bool& flag) : flag_(flag) { flag_ = true; }
  ~Flag() { flag_ = false; }
  Flag(const Flag&) = delete;
  Flag& operator=(const Flag&) = delete;

 private:
  bool& flag_;
};

// Whether two arrays share memory.
bool overlap(const Vec& a, const Vec& b) {
  const double *a0 = a.data(), *b0 = b.data();
  return a0 < b0 + b.shape(0) && b0 < a0 + a.shape(0);
}

// ---------------------------------------------------------------------------- the window
// The span over which the loop answers solve steps itself (NativeLoop::arm), and what it
// keeps of the solves it accepted there (NativeLoop::window).
struct Window {
  bool armed = false;
  // The phase sampled (its start and end [s]) and the stance mask's span (start, end, swing
  // duration [s]; whether the mask is the block's before and after the swing ends), compared
  // as hexapod_env.planner.trajectory.Planner.stance_window says.
  double phase_start = 0.0, phase_end = 0.0;
  double start = 0.0, end = 0.0, swing = 0.0;
  bool early = false, late = false;
  nb::object kernel, sampling, phase, state, walk, stance;
  // The warm-step arguments by the active set guessed, the first or the second of the stance
  // set's pair of buffers: a solve on either writes its new active set into the other.
  nb::object warm[2];
  int side = 0;
  Vec tau, tau_kept;  // the kernel's applied torque (18,), and its copy at each acceptance
  // A modulated plan's clock: clock(t, clock_args, out) writes the modulation at time t [s]
  // into out (11,) and returns planner time [s]; none: planner time is time. The solve
  // steps' modulation goes into `modulation` (the kernel's), copied into modulation_kept at
  // each acceptance; the stance tests' into `scratch`.
  nb::object clock, clock_args, modulation_out, scratch;
  std::optional<Vec> modulation, modulation_kept;
  // Since the walker last took them: solves accepted, and the last one's time [s],
  // predicted power [W] and wall time [s].
  int64_t accepted = 0;
  double last_t = 0.0, last_tau = 0.0, predicted = 0.0, seconds = 0.0;

  // Close the window and drop its references (its state arguments hold the loop's ctrl view,
  // whose owner is the loop: kept, they would keep the loop alive).
  void close() {
    armed = false;
    kernel = sampling = phase = state = walk = stance = nb::object();
    clock = clock_args = modulation_out = scratch = nb::object();
    warm[0] = warm[1] = nb::object();
    tau = tau_kept = Vec();
    modulation.reset(), modulation_kept.reset();
  }

  // Planner time [s] at time t [s], the modulation written into out.
  double planner_time(double t, const nb::object& out) const {
    if (!clock.is_valid()) return t;
    nb::object tau = clock(t, clock_args, out);
    double value;
    if (!nb::try_cast<double>(tau, value)) {
      throw std::invalid_argument("arm: the clock must return planner time [s] as a float");
    }
    return value;
  }

  // Planner.keeps_stance at planner time tau [s] for the block's mask.
  bool keeps(double tau) const {
    if (!(start <= tau && tau < end)) return false;
    return tau - start < swing ? early : late;
  }

  // Walker._held_steps: how many of the (at most `limit`) steps after the one at t [s] keep
  // the block's mask, the clock advancing by dt [s] each step.
  int64_t held(double t, int64_t limit, double dt) const {
    if (limit <= 0) return limit;
    double last = t;
    for (int64_t i = 0; i < limit; ++i) last += dt;  // as MuJoCo's clock advances
    if (keeps(planner_time(last, scratch))) return limit;
    double x = t;
    for (int64_t i = 0; i < limit; ++i) {
      x += dt;
      if (!keeps(planner_time(x, scratch))) return i;
    }
    return limit;
  }
};

// ------------------------------------------------------------------------------ the loop
class NativeLoop {
 public:
  // mjb: the model's MJB bytes; trunk_body, foot_sites: indices in it; normal (3,): the
  // terrain normal; fall_height [m], cos_tilt [-]: the fall check's thresholds; ground
  // (n, 2): a course's profile (no rows on a plane); power_c, power_r, power_regen (18,):
  // eq. (13)'s coefficients of the walker's meter; controls, q_refs (qp_every, 18): the
  // block's arrays (shared with the walker); solve_state, solve_layout: the solve state's
  // buffer and its table of (offset, rows, columns), one row per array of kStateRows.
  NativeLoop(Bytes mjb, int trunk_body, std::vector<int> foot_sites, Vec normal,
             double fall_height, double cos_tilt, Mat ground, Vec power_c, Vec power_r,
             Vec power_regen, Mat controls, Mat q_refs, Vec solve_state, Table solve_layout)
      : trunk_body_(trunk_body),
        foot_sites_(std::move(foot_sites)),
        fall_height_(fall_height),
        cos_tilt_(cos_tilt),
        controls_(controls),
        q_refs_(q_refs),
        solve_state_(solve_state) {
    {
      ErrorScope scope;
      model_.reset(mj_loadModelBuffer(mjb.data(), static_cast<mjtSize>(mjb.shape(0))));
      if (!model_) throw std::invalid_argument("mjb: MuJoCo could not load these model bytes");
      data_.reset(mj_makeData(model_.get()));
    }
    if (!data_) throw std::runtime_error("MuJoCo could not allocate the loop's mjData");
    check_sizes(normal, ground, power_c, power_r, power_regen);
    take_layout(solve_layout);
    for (int a = 0; a < 3; ++a) normal_[a] = normal(a);
    for (size_t i = 0; i < ground.shape(0); ++i) {
      ground_.push_back(ground(i, 0));
      ground_.push_back(ground(i, 1));
    }
    for (int j = 0; j < kJoints; ++j) {
      c_[j] = power_c(j);
      r_[j] = power_r(j);
      regen_[j] = power_regen(j);
    }
    state_size_ = mj_stateSize(model_.get(), kStateSpec);
    before_.resize(state_size_);
    last_.resize(state_size_);
    warnings_before_.resize(2 * mjNWARNING);
    warnings_last_.resize(2 * mjNWARNING);
  }

  NativeLoop(const NativeLoop&) = delete;
  NativeLoop& operator=(const NativeLoop&) = delete;

  int state_size() const { return state_size_; }

  // This mjData's actuator controls (the fast solve step writes them in a run).
  View ctrl() { return view(data_->ctrl, {size_t(model_->nu)}); }

  // Run up to n physics steps as Walker._step would, from the integration state `state`
  // (mj_getState's) and MuJoCo warning counts `warnings` (mjNWARNING, 2: lastinfo, number)
  // of the walker's MjData.
  //
  // block (3,) int64: the block's next row, the steps left in it (Walker._block_left) and
  // how many of the next steps are known to keep its stance mask. A step with none of the
  // last left, which an open window (arm()) does not answer, calls solve(t [s], steps left
  // in the block, whether the window's kernel refused this step) after mj_step1, block then
  // holding the loop's position in the block; it answers kSolved (a fast solve step, its
  // controls written into ctrl), kHeld (a held step after all), kSolvedInPython (the walker
  // solved the step, and counts its status once it ends; its controls written into ctrl) or
  // kHandBack (the walker runs the step itself), and writes reply (4,) int64: the block's
  // next row and steps left after a solve, how many of the next steps keep the stance, and 1
  // where the walk stops after this step.
  // steps (1,) int64: the walk's step count; meter (4,): the energy accumulator; counts
  // (3,) int64: the solved and held steps run and which came first (-1: neither yet); the
  // walker may empty it in solve(); samples (2,): the largest slip and tracking error;
  // stance (6,) bool and anchors (6, 3): the block's stance mask and the feet's touchdown
  // points, for the slip samples every slip_every steps.
  //
  // Returns (steps run, how the run ended, state check code, clock reset), also written into
  // outcome (4,) int64 just before returning (its first item is -1 until then, so that a
  // caller interrupted as the call returns still knows how it ended). kDone: all n run;
  // kEvent: the last step run stops the walk (a state check code, MuJoCo's reset of the
  // clock, or the walker's stop); kHandBack: the step after those run was handed back,
  // undone. `state` and `warnings` then hold the integration state and warnings before the
  // last step run with the controls it applied (kDone, kEvent), or before the step handed
  // back (kHandBack).
  // A signal handler that raises (Ctrl-C's KeyboardInterrupt) is run before each step; its
  // exception leaves the loop as any other, with the state before that step.
  nb::tuple run(int n, Vec state, Warnings warnings, Ints block, Ints steps, Vec meter,
                Ints counts, Ints reply, Vec samples, Mask stance, Mat anchors, double dt,
                int slip_every, nb::callable solve, Ints outcome) {
    if (running_) throw std::invalid_argument("run: the loop is running (a call from inside it)");
    if (state.shape(0) != size_t(state_size_)) throw std::invalid_argument("state: wrong size");
    if (warnings.shape(0) != size_t(mjNWARNING) || warnings.shape(1) != 2) {
      throw std::invalid_argument("warnings must be (mjNWARNING, 2)");
    }
    if (block.shape(0) != 3 || steps.shape(0) != 1 || meter.shape(0) != 4 ||
        counts.shape(0) != 3 || reply.shape(0) != 4 || samples.shape(0) != 2 ||
        stance.shape(0) != kLegs || anchors.shape(0) != kLegs || anchors.shape(1) != 3 ||
        outcome.shape(0) != 4) {
      throw std::invalid_argument(
          "block, steps, meter, counts, reply, samples, stance, anchors or outcome");
    }
    outcome(0) = -1;
    Flag running(running_);
    if (slip_every < 1) throw std::invalid_argument("slip_every must be >= 1");
    window_.close();  // a run starts with the window closed: solve() opens it
    ErrorScope scope;
    mj_setState(model_.get(), data_.get(), state.data(), kStateSpec);
    for (int w = 0; w < mjNWARNING; ++w) {
      data_->warning[w].lastinfo = warnings(w, 0);
      data_->warning[w].number = warnings(w, 1);
    }
    int64_t row = block(0), left = block(1), hold = block(2);
    check_block(row, left, hold);
    int done = 0, ending = kDone, code = 0;
    bool clock_reset = false;
    const int nv = model_->nv;
    double qvel_before[kJoints];
    try {
      while (done < n) {
        double t_before = data_->time;
        save(before_, warnings_before_);
        if (PyErr_CheckSignals() != 0) throw nb::python_error();  // before this step
        std::memcpy(qvel_before, data_->qvel + 6, sizeof(qvel_before));
        int counted = -1;  // 0: a solve, 1: a held step, -1: counted by the walker
        bool stop = false;
        if (hold > 0 && left > 0) {  // a held step: the block's next controls
          counted = 1;
          write_controls(row);
          row += 1, left -= 1, hold -= 1;
          save(last_, warnings_last_);
          mj_step(model_.get(), data_.get());
        } else {
          mj_step1(model_.get(), data_.get());
          write_solve_state();
          int answer = -1;
          bool refused = false;
          double tau = 0.0;
          if (window_.armed) {
            tau = window_.planner_time(t_before,
                                       left > 0 ? window_.scratch : window_.modulation_out);
          }
          if (window_.armed && window_.keeps(tau)) {  // answered here, as the walker would
            if (left > 0) {
              answer = kHeld;
              reply(2) = window_.held(t_before, left - 1, dt);
            } else if (window_.phase_start <= tau && tau < window_.phase_end) {
              if (window_solve(t_before, tau)) {
                answer = kSolved;
                int64_t n_block = static_cast<int64_t>(controls_.shape(0));
                reply(0) = 1, reply(1) = n_block - 1, reply(3) = 0;
                reply(2) = window_.held(t_before, n_block - 1, dt);
              } else {
                refused = true;
              }
            }
          }
          if (answer < 0) {
            window_.close();  // the walker may change what the window holds
            block(0) = row, block(1) = left, block(2) = hold;  // the walker may read it
            Flag answering(in_callback_);
            answer = nb::cast<int>(solve(t_before, left, refused));
          }
          if (answer == kHeld) {
            counted = 1;
            check_block(row, left, 0);
            if (left < 1) throw std::invalid_argument("solve: a held step with no step left");
            write_controls(row);
            row += 1, left -= 1, hold = reply(2);
          } else if (answer == kSolved || answer == kSolvedInPython) {
            counted = answer == kSolved ? 0 : -1;
            row = reply(0), left = reply(1), hold = reply(2);
            stop = reply(3) != 0;
          } else if (answer == kHandBack) {  // the walker runs this step in Python
            restore(before_, warnings_before_);
            ending = kHandBack;
            break;
          } else {
            throw std::invalid_argument("solve: no such answer");
          }
          check_block(row, left, hold);
          save(last_, warnings_last_);
          mj_step2(model_.get(), data_.get());
        }
        if (counted >= 0) {
          counts(counted) += 1;
          if (counts(2) < 0) counts(2) = counted;
        }
        double p = total_power(c_, r_, regen_, qvel_before, data_->actuator_force, kJoints);
        meter(0) += p * dt;
        meter(1) += dt;
        meter(2) = p;
        if (p > meter(3)) meter(3) = p;
        code = state_check(nv);
        steps(0) += 1;
        done += 1;
        clock_reset = data_->time <= t_before;
        if (code || clock_reset || stop) {
          ending = kEvent;
          break;
        }
        if (steps(0) % slip_every == 0) sample(row, stance, anchors, samples);
      }
    } catch (...) {
      // The steps run so far stand (metered and counted); the walker gets the state before
      // the step that failed, and the block as it was then.
      window_.close();
      block(0) = row, block(1) = left, block(2) = hold;
      copy_out(before_, warnings_before_, state, warnings);
      mj_resetData(model_.get(), data_.get());  // MuJoCo's stack, left mid-call
      throw;
    }
    window_.close();
    block(0) = row, block(1) = left, block(2) = hold;
    if (ending == kHandBack) {
      copy_out(before_, warnings_before_, state, warnings);
    } else {
      copy_out(last_, warnings_last_, state, warnings);
    }
    outcome(0) = done, outcome(1) = ending, outcome(2) = code, outcome(3) = clock_reset;
    return nb::make_tuple(done, ending, code, clock_reset);
  }

  // The integration state and warnings before the step running now (or handed back last)
  // into state and warnings, as run() hands them back.
  void before(Vec state, Warnings warnings) {
    if (state.shape(0) != size_t(state_size_)) throw std::invalid_argument("state: wrong size");
    if (warnings.shape(0) != size_t(mjNWARNING) || warnings.shape(1) != 2) {
      throw std::invalid_argument("warnings must be (mjNWARNING, 2)");
    }
    copy_out(before_, warnings_before_, state, warnings);
  }

  // Open the window until the next call back (see the top of this file), from inside solve()
  // after a fast solve step. kernel(sampling, tau, phase, state, walk, stance,
  // warm) is the fast step's kernel, returning (code, predicted power [W]), 0 accepted;
  // `args` = (sampling, phase, state, walk, stance), passed as they are; warm: the two
  // warm-step arguments (guessing the first of the pair, the second); side: which one the next
  // solve starts from (0 or 1); tau: the kernel's applied torque (18,), copied into tau_kept at
  // each acceptance; phase_span (2,): the phase's start and end [s]; stance_span (3,): the
  // mask's start, end and swing duration [s]; early, late: whether the mask holds before and
  // after the swing ends (spans in planner time). A modulated plan's clock (Window::clock)
  // comes with its clock_args and three (11,) arrays: the kernel's modulation, its copy at
  // each acceptance and a scratch one.
  void arm(nb::callable kernel, nb::tuple args, nb::tuple warm, int side, Vec tau, Vec tau_kept,
           Vec phase_span, Vec stance_span, bool early, bool late, nb::object clock,
           nb::object clock_args, nb::object modulation, nb::object modulation_kept,
           nb::object scratch) {
    if (!in_callback_) {
      throw std::invalid_argument("arm: only from the solve callback of a running loop");
    }
    if (args.size() != 5 || warm.size() != 2) {
      throw std::invalid_argument("arm: args must hold 5 items and warm 2");
    }
    if (side < 0 || side > 1) throw std::invalid_argument("arm: side must be 0 or 1");
    if (tau.shape(0) != kJoints || tau_kept.shape(0) != kJoints || overlap(tau, tau_kept)) {
      throw std::invalid_argument("arm: tau and tau_kept must be (18,), apart");
    }
    if (phase_span.shape(0) != 2 || stance_span.shape(0) != 3) {
      throw std::invalid_argument("arm: phase_span must be (2,) and stance_span (3,)");
    }
    bool clocked = !clock.is_none();
    std::optional<Vec> modulations[3];
    if (clocked) {  // each a float64 array of 11 as it is, not a converted copy
      nb::object given[3] = {modulation, modulation_kept, scratch};
      for (int i = 0; i < 3; ++i) {
        Vec v;
        if (!nb::try_cast<Vec>(given[i], v, false) || v.shape(0) != kModulation) {
          throw std::invalid_argument("arm: a clock needs modulation, modulation_kept and "
                                      "scratch, each a float64 array (11,)");
        }
        modulations[i] = v;
      }
      if (overlap(*modulations[0], *modulations[1])) {
        throw std::invalid_argument("arm: modulation and modulation_kept must lie apart");
      }
    }
    Window& w = window_;
    w.kernel = kernel;
    w.sampling = args[0], w.phase = args[1], w.state = args[2], w.walk = args[3];
    w.stance = args[4];
    for (int i = 0; i < 2; ++i) w.warm[i] = warm[i];
    w.side = side;
    w.tau = tau, w.tau_kept = tau_kept;
    w.phase_start = phase_span(0), w.phase_end = phase_span(1);
    w.start = stance_span(0), w.end = stance_span(1), w.swing = stance_span(2);
    w.early = early, w.late = late;
    w.clock = clocked ? clock : nb::object();
    w.clock_args = clock_args;
    if (clocked) {
      w.modulation = modulations[0], w.modulation_kept = modulations[1];
      w.modulation_out = modulation, w.scratch = scratch;
    }
    w.accepted = 0;
    w.armed = true;
  }

  // What the window kept since the walker last asked: (solves accepted, the active set the
  // next one starts from (0 or 1, as arm's side), the last one's time and planner time [s],
  // predicted power [W] and wall time [s]); its count then starts again from zero.
  nb::tuple window() {
    if (running_ && !in_callback_) {
      throw std::invalid_argument("window: not from inside the loop's own steps");
    }
    Window& w = window_;
    nb::tuple out =
        nb::make_tuple(w.accepted, w.side, w.last_t, w.last_tau, w.predicted, w.seconds);
    w.accepted = 0;
    return out;
  }

 private:
  // One fast solve step of the window at time t [s], planner time tau [s]: whether the
  // kernel accepted it (then ctrl and the block's controls are written, and the window keeps
  // what the walker would).
  bool window_solve(double t, double tau) {
    Window& w = window_;
    auto begin = std::chrono::steady_clock::now();
    nb::object result = w.kernel(w.sampling, tau - w.phase_start, w.phase, w.state, w.walk,
                                 w.stance, w.warm[w.side]);
    if (!w.armed) throw std::invalid_argument("arm: the window closed in its own kernel call");
    int64_t code;
    double predicted;
    if (!nb::isinstance<nb::tuple>(result) || nb::len(result) != 2 ||
        !nb::try_cast<int64_t>(result[0], code) || !nb::try_cast<double>(result[1], predicted)) {
      throw std::invalid_argument("arm: the kernel must return (code, predicted power [W])");
    }
    if (code != 0) return false;
    std::memcpy(w.tau_kept.data(), w.tau.data(), sizeof(double) * kJoints);
    if (w.clock.is_valid()) {
      std::memcpy(w.modulation_kept->data(), w.modulation->data(), sizeof(double) * kModulation);
    }
    w.predicted = predicted;
    w.side = 1 - w.side;
    w.last_t = t, w.last_tau = tau;
    w.accepted += 1;
    std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - begin;
    w.seconds = elapsed.count();
    return true;
  }

  static void copy_out(const std::vector<double>& from, const std::vector<int>& from_warnings,
                       Vec& state, Warnings& warnings) {
    std::memcpy(state.data(), from.data(), sizeof(double) * from.size());
    for (int w = 0; w < mjNWARNING; ++w) {
      warnings(w, 0) = from_warnings[2 * w];
      warnings(w, 1) = from_warnings[2 * w + 1];
    }
  }

  void check_sizes(const Vec& normal, const Mat& ground, const Vec& c, const Vec& r,
                   const Vec& regen) {
    if (normal.shape(0) != 3) throw std::invalid_argument("normal must be (3,)");
    if (ground.shape(1) != 2) throw std::invalid_argument("ground must be (n, 2)");
    if (c.shape(0) != kJoints || r.shape(0) != kJoints || regen.shape(0) != kJoints) {
      throw std::invalid_argument("power coefficients must be (18,)");
    }
    if (model_->nu != kJoints || model_->nv != kJoints + 6 || model_->nq != kJoints + 7) {
      throw std::invalid_argument("mjb: not the hexapod (18 actuated joints on a free trunk)");
    }
    if (foot_sites_.size() != kLegs) throw std::invalid_argument("foot_sites must name 6 sites");
    for (int s : foot_sites_) {
      if (s < 0 || s >= model_->nsite) throw std::invalid_argument("foot_sites: no such site");
    }
    if (trunk_body_ < 0 || trunk_body_ >= model_->nbody) {
      throw std::invalid_argument("trunk_body: no such body");
    }
    if (controls_.shape(1) != kJoints || q_refs_.shape(1) != kJoints ||
        controls_.shape(0) != q_refs_.shape(0) || controls_.shape(0) < 1) {
      throw std::invalid_argument("controls and q_refs must be (qp_every, 18)");
    }
  }

  // The solve state's rows (hexapod_env.walker.fast.STATE_ROWS): qpos, qvel, qfrc_bias,
  // cdof, subtree_com, site_xpos, the trunk's xmat, and the dense mass matrix.
  static constexpr int kStateRows = 8;

  // Check the solve state's table against this model (each row's rows and columns, inside
  // the buffer) and keep its offsets.
  void take_layout(const Table& layout) {
    const mjModel* m = model_.get();
    const int64_t shapes[kStateRows][2] = {{1, m->nq},     {1, m->nv},    {1, m->nv},
                                           {m->nv, 6},     {m->nbody, 3}, {m->nsite, 3},
                                           {1, 9},         {m->nv, m->nv}};
    if (layout.shape(0) != kStateRows || layout.shape(1) != 3) {
      throw std::invalid_argument("solve_layout must be (8, 3)");
    }
    const int64_t total = static_cast<int64_t>(solve_state_.shape(0));
    for (int i = 0; i < kStateRows; ++i) {
      int64_t offset = layout(i, 0), size = shapes[i][0] * shapes[i][1];
      if (layout(i, 1) != shapes[i][0] || layout(i, 2) != shapes[i][1] || offset < 0 ||
          offset > total - size) {
        throw std::invalid_argument("solve_layout: row " + std::to_string(i) +
                                    " does not fit this model or solve_state");
      }
      state_offsets_[i] = offset;
      state_sizes_[i] = size;
    }
  }

  // What the fast solve step reads of this mjData after mj_step1, into the solve state.
  void write_solve_state() {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    double* out = solve_state_.data();
    const double* from[kStateRows - 1] = {d->qpos, d->qvel, d->qfrc_bias, d->cdof,
                                          d->subtree_com, d->site_xpos, d->xmat + 9 * trunk_body_};
    for (int i = 0; i < kStateRows - 1; ++i) {
      std::memcpy(out + state_offsets_[i], from[i], sizeof(double) * state_sizes_[i]);
    }
    mj_fullM(m, d, out + state_offsets_[kStateRows - 1]);
  }

  View view(double* data, std::initializer_list<size_t> shape) {
    nb::object owner = nb::find(this);
    return View(data, shape.size(), shape.begin(), owner);
  }

  // A block position the loop may step from: rows row .. row + left - 1 of the block's
  // controls exist, and at most `left` steps are known to hold.
  void check_block(int64_t row, int64_t left, int64_t hold) const {
    int64_t rows = static_cast<int64_t>(controls_.shape(0));
    if (row < 0 || left < 0 || hold < 0 || row + left > rows || (row == 0 && left > 0)) {
      throw std::invalid_argument("block: row, steps left or steps held out of the block");
    }
  }

  void write_controls(int64_t row) {
    for (int j = 0; j < kJoints; ++j) data_->ctrl[j] = controls_(row, j);
  }

  void save(std::vector<double>& state, std::vector<int>& warnings) {
    mj_getState(model_.get(), data_.get(), state.data(), kStateSpec);
    for (int w = 0; w < mjNWARNING; ++w) {
      warnings[2 * w] = data_->warning[w].lastinfo;
      warnings[2 * w + 1] = data_->warning[w].number;
    }
  }

  void restore(const std::vector<double>& state, const std::vector<int>& warnings) {
    mj_setState(model_.get(), data_.get(), state.data(), kStateSpec);
    for (int w = 0; w < mjNWARNING; ++w) {
      data_->warning[w].lastinfo = warnings[2 * w];
      data_->warning[w].number = warnings[2 * w + 1];
    }
  }

  // hexapod_env.walker.config.state_check on this mjData.
  int state_check(int nv) const {
    for (int w : kBadStateWarnings) {
      if (data_->warning[w].number) return kWarned;
    }
    bool bad = false;
    const double* qpos = data_->qpos;
    const double* qvel = data_->qvel;
    for (int i = 0; i < model_->nq; ++i) bad |= (qpos[i] - qpos[i]) != 0.0;
    for (int i = 0; i < nv; ++i) bad |= (qvel[i] - qvel[i]) != 0.0;
    if (bad) return kDiverged;
    const double* xmat = data_->xmat + 9 * trunk_body_;
    const double* n = normal_;
    double height = qpos[0] * n[0] + qpos[1] * n[1] + qpos[2] * n[2];
    double up = xmat[2] * n[0] + xmat[5] * n[1] + xmat[8] * n[2];
    if (!ground_.empty()) {
      double z, rise;
      ground_height(ground_, qpos[0], &z, &rise);
      height -= z;
      up = (xmat[8] - rise * xmat[2]) / std::sqrt(1.0 + rise * rise);
    }
    if (height < fall_height_ || up < cos_tilt_) return kFell;
    return 0;
  }

  // Walker._check_slip with traces off: hexapod_env.walker.config.slip_sample (the stance
  // set is the one the feet were last sampled in) and tracking_error (against the block's
  // reference of the step, row - 1).
  void sample(int64_t row, const Mask& stance, Mat& anchors, Vec& samples) {
    double worst = -1.0;
    for (int leg = 0; leg < kLegs; ++leg) {
      if (!stance(leg)) continue;
      const double* f = data_->site_xpos + 3 * foot_sites_[leg];
      double d0 = f[0] - anchors(leg, 0), d1 = f[1] - anchors(leg, 1);
      double d2 = f[2] - anchors(leg, 2);
      double along = d0 * normal_[0] + d1 * normal_[1] + d2 * normal_[2];
      d0 = d0 - along * normal_[0], d1 = d1 - along * normal_[1], d2 = d2 - along * normal_[2];
      worst = py_max(worst, std::sqrt(d0 * d0 + d1 * d1 + d2 * d2));
    }
    samples(0) = py_max(samples(0), worst);
    int64_t r = row - 1 > 0 ? row - 1 : 0;
    double err = 0.0;
    for (int j = 0; j < kJoints; ++j) {
      err = py_max(err, std::abs(q_refs_(r, j) - data_->qpos[7 + j]));
    }
    samples(1) = py_max(samples(1), err);
  }

  struct ModelDeleter {
    void operator()(mjModel* m) const { mj_deleteModel(m); }
  };
  struct DataDeleter {
    void operator()(mjData* d) const { mj_deleteData(d); }
  };
  std::unique_ptr<mjModel, ModelDeleter> model_;
  std::unique_ptr<mjData, DataDeleter> data_;
  int trunk_body_;
  std::vector<int> foot_sites_;
  double normal_[3];
  double fall_height_, cos_tilt_;
  std::vector<double> ground_;
  double c_[kJoints], r_[kJoints], regen_[kJoints];
  Mat controls_, q_refs_;
  Vec solve_state_;
  int64_t state_offsets_[kStateRows] = {};  // take_layout's, checked against the model
  int64_t state_sizes_[kStateRows] = {};
  int state_size_ = 0;
  std::vector<double> before_, last_;
  std::vector<int> warnings_before_, warnings_last_;
  Window window_;
  bool running_ = false, in_callback_ = false;  // in run(); in its solve callback
};

NB_MODULE(_native, m) {
  m.doc() = "The walker's compiled loop (hexapod_env.walker.native).";
  m.attr("HEADER_VERSION") = mjVERSION_HEADER;
  m.def("library_version", [] { return mj_version(); }, "mj_version() of the loaded MuJoCo.");
  m.attr("DONE") = kDone;
  m.attr("EVENT") = kEvent;
  m.attr("HAND_BACK") = kHandBack;
  m.attr("SOLVED") = kSolved;
  m.attr("HELD") = kHeld;
  m.attr("SOLVED_IN_PYTHON") = kSolvedInPython;
  nb::exception<MujocoError>(m, "MujocoFatalError");
  // Array arguments are taken as they are (noconvert): a copy made to convert one would
  // leave the walker's own buffer unwritten.
  auto array = [](const char* name) { return nb::arg(name).noconvert(); };
  nb::class_<NativeLoop>(m, "NativeLoop")
      .def(nb::init<Bytes, int, std::vector<int>, Vec, double, double, Mat, Vec, Vec, Vec, Mat,
                    Mat, Vec, Table>(),
           array("mjb"), nb::arg("trunk_body"), nb::arg("foot_sites"), array("normal"),
           nb::arg("fall_height"), nb::arg("cos_tilt"), array("ground"), array("power_c"),
           array("power_r"), array("power_regen"), array("controls"), array("q_refs"),
           array("solve_state"), array("solve_layout"))
      .def_prop_ro("state_size", &NativeLoop::state_size)
      .def("ctrl", &NativeLoop::ctrl)
      .def("run", &NativeLoop::run, nb::arg("n"), array("state"), array("warnings"),
           array("block"), array("steps"), array("meter"), array("counts"), array("reply"),
           array("samples"), array("stance"), array("anchors"), nb::arg("dt"),
           nb::arg("slip_every"), nb::arg("solve"), array("outcome"))
      .def("before", &NativeLoop::before, array("state"), array("warnings"))
      .def("arm", &NativeLoop::arm, nb::arg("kernel"), nb::arg("args"), nb::arg("warm"),
           nb::arg("side"), array("tau"), array("tau_kept"), array("phase_span"),
           array("stance_span"), nb::arg("early"), nb::arg("late"), nb::arg("clock").none() = nb::none(),
           nb::arg("clock_args").none() = nb::none(), nb::arg("modulation").none() = nb::none(),
           nb::arg("modulation_kept").none() = nb::none(), nb::arg("scratch").none() = nb::none())
      .def("window", &NativeLoop::window);
}
