// Parameter structs: the one place that owns the model (Table 1), the gains
// (Table 2 + ERRATA #15), rates, sensors and scenario settings. Plain data;
// loading, ranges and units live in config.cpp.
#pragma once
#include <array>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace quad {

// A profile that cannot be used (an unknown key or law, a value out of range): exit 2.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Vec6 = std::array<double, 6>;  // [x, y, z, phi, theta, psi]

// Table 1 (ERRATA #5: translational K in N s/m, rotational K in N m s^2).
struct VehicleParams {
  double mass_kg = 0.74;
  double jx = 0.004, jy = 0.004, jz = 0.0084;  // [kg m^2]
  double arm_m = 0.21;                          // l [m]
  double g = 9.81;                              // [m/s^2]
  std::array<double, 3> k_trans{5.567e-5, 5.567e-5, 5.567e-5};  // Kx,Ky,Kz [N s/m]
  std::array<double, 3> k_rot{5.567e-5, 5.567e-5, 5.567e-5};    // KPhi,KTheta,KPsi [N m s^2]
  double b_thrust = 2.9e-5;     // b [N s^2]
  double d_drag = 1.1e-6;       // d [N m s^2]
  double jr = 2.838e-5;         // rotor inertia [kg m^2]
  double rotor_min_rad_s = 0.0;
  double rotor_max_rad_s = 400.0;
  double motor_tau_s = 0.0;     // first-order motor lag; 0 = ideal motors
  // Which vehicle of a fleet this is (docs/fleet.md): the namespace of its
  // topics ("": the single vehicle, the table's names) and its place in the
  // formation (the scenario flown shifted by it) and where it stands on the
  // ground before take-off; the take-off moves it from there to its place.
  std::string name;
  std::array<double, 2> offset_m{0.0, 0.0};  // [x, y] [m]
  std::array<double, 2> start_m{0.0, 0.0};   // [x, y] [m]
  // How deploy/up.sh runs its flying components: "components", a process
  // each; "process", all as threads of one quad-vehicle (docs/fleet.md).
  std::string deployment = "components";
};

// One sliding-mode channel group (Table 2).
struct SmcGains {
  double kappa = 0.5;   // kappa_h of eq. (8), ERRATA #9
  double gamma = 1.5;   // 1 < gamma < 2
  double tau1 = 50.0;   // proportional reaching gain [1/s^2]
  double tau2 = 0.05;   // constant reaching gain [acceleration units]
  double beta1 = 3.0;   // supertwisting, eq. (23)
  double beta2 = 4.0;
};

// Regularisation of the "practical" form (ERRATA, practical notes).
struct PracticalParams {
  // epsilon of e_dot/(|e_dot|+eps)^(gamma-1): sets the damping near e_dot = 0
  // (slope 1/(kappa gamma sqrt(eps)) for gamma = 1.5): about critical damping
  // against tau1 with Table 2's gains.
  double eps_edot_attitude = 2.0;   // [rad/s]
  double eps_edot_position = 0.02;  // [m/s]
  // boundary layer of sat(sigma/eps) in sign(sigma) and the supertwisting term.
  // The position layer is wide: |sigma|^(1/2) sign(sigma) has infinite slope at 0
  // and, after figure8's printed velocity jump, drives the position loop into
  // tilt and torque saturation; with 1 m the loop survives 8 ms of actuator
  // latency (0.02 m: < 3 ms), at the same tracking error.
  double eps_sigma_attitude = 0.02;  // [rad]
  double eps_sigma_position = 1.0;   // [m]
  double gyro_lpf_hz = 80.0;  // low-pass on measured rates (attitude law)
  double vel_lpf_hz = 15.0;   // low-pass on measured velocity (position law)
  double st_integral_limit = 10.0;  // |beta2 * integral| clamp (anti-windup) [acc units]
  double bumpless_tau_s = 0.3;      // decay of the hand-over offset after a swap
};

// PX4-style cascade baseline.
struct PidGains {
  std::array<double, 3> pos_p{1.0, 1.0, 1.5};   // [1/s]
  std::array<double, 3> vel_p{4.0, 4.0, 6.0};   // [1/s]
  std::array<double, 3> vel_i{1.0, 1.0, 2.0};   // [1/s^2]
  std::array<double, 3> vel_d{0.1, 0.1, 0.0};   // [-]
  std::array<double, 3> att_p{8.0, 8.0, 4.0};   // [1/s]
  std::array<double, 3> rate_p{40.0, 40.0, 20.0};   // [1/s]
  std::array<double, 3> rate_i{20.0, 20.0, 10.0};   // [1/s^2]
  std::array<double, 3> rate_d{0.5, 0.5, 0.0};      // [-]
  double integrator_limit = 5.0;                    // [acceleration units]
};

struct Gains {
  SmcGains position{0.5, 1.5, 50.0, 0.05, 3.0, 4.0};
  SmcGains attitude{0.01, 1.5, 500.0, 0.001, 3.0, 4.0};
  PracticalParams practical;
  PidGains pid;
};

struct ObserverParams {
  Vec6 gain_l{50.0, 50.0, 6.0, 6.0, 6.0, 6.0};  // L_h of eq. (6), Table 2 [1/s]
  double output_lpf_hz = 10.0;                    // practical: low-pass on Delta-hat; 0 = off
};

struct LimitParams {
  double tilt_max_deg = 35.0;     // |phi_d|, |theta_d|
  double uz_floor_g = 0.3;        // U_z >= 0.3 g (ERRATA #7)
  double mixer_raise_ceiling_g = 1.0;  // the mixer raises the collective for roll/pitch up to m g, never more
  double cmd_filter_wn = 100.0;   // ERRATA #8 [rad/s]
  double cmd_filter_zeta = 0.7;
  double cmd_filter_rate_max = 10.0;   // [rad/s]
  double cmd_filter_acc_max = 500.0;   // [rad/s^2]
};

// Reference governor of the position controller (docs/fault-tolerance.md#failsafe): after an
// outage the vehicle can be metres behind a moving reference; once tracking
// has been established, an error beyond error_m makes the controller track a
// point that starts at the vehicle, stays within leash_m of it, and closes on
// the reference at up to closing_speed_m_s (faster than the reference moves)
// with at most accel_m_s2. error_m = 0: off.
struct RecoveryParams {
  double error_m = 0.5;            // position error that starts a recovery [m]
  double leash_m = 0.1;            // the governed point never leads the vehicle by more [m]
  double closing_speed_m_s = 1.0;  // approach speed relative to the reference [m/s]
  double closing_gain_1_s = 1.0;   // approach slows as gain * distance near the reference [1/s]
  double accel_m_s2 = 2.0;         // the governed point's acceleration bound [m/s^2]
};

struct RateParams {
  double plant_hz = 1000.0;
  int plant_substeps = 1;        // RK4 substeps per plant period (1, 2 and 4 agree to 0.1 mm on figure8)
  double sensors_hz = 1000.0;
  double observer_hz = 1000.0;
  double attitude_hz = 1000.0;
  double position_hz = 200.0;
  double trajectory_hz = 100.0;
  double health_hz = 2.0;
  // The controllers' SHARED diagnostic copies (quad/*/..._all): every
  // instance's output, standbys included, for the recorder. The active
  // instance's full-rate output is on the exclusive topic already; at 1 kHz
  // the copy cost ~4 % of a core in deliveries for no new information.
  double diag_hz = 100.0;
};

struct SensorParams {
  bool noise = true;
  double position_std_m = 0.001;
  double velocity_std_m_s = 0.005;
  double attitude_std_rad = 0.001;
  double rate_std_rad_s = 0.002;
  double accel_std_m_s2 = 0.09;
  double gyro_bias_walk = 1e-4;  // [rad/s/sqrt(s)]
  double accel_bias_walk = 0.0;  // [m/s^2/sqrt(s)]; 0 = no accelerometer bias (and no extra draws)
};

// The state estimator (components/estimator) and the motion-capture sensor it
// fuses with the IMU (docs/estimation.md). kind none: the controllers fly on
// the full-state noise of SensorParams, as the paper does.
struct EstimatorParams {
  std::string kind = "none";          // ekf | none
  // Motion capture: position and yaw, sampled at mocap_hz, delivered
  // mocap_latency_ms later; lost at random (mocap_loss_pct) and in dropout
  // windows ("T:MS; T:MS": from sim time T [s] for MS [ms]).
  double mocap_hz = 100.0;
  double mocap_latency_ms = 10.0;
  double mocap_position_std_m = 0.001;
  double mocap_yaw_std_rad = 0.005;
  double mocap_loss_pct = 0.0;
  std::string mocap_dropouts;
  // The filter: it fuses at horizon_ms behind the newest IMU sample (>= the
  // latency) and predicts to the present on the buffered IMU samples.
  double horizon_ms = 25.0;
  // What the filter assumes of its IMU (per 1 kHz sample, as SensorParams).
  double gyro_std_rad_s = 0.002;
  double accel_std_m_s2 = 0.09;
  double gyro_bias_walk = 1e-4;       // [rad/s/sqrt(s)]
  double accel_bias_walk = 1e-3;      // [m/s^2/sqrt(s)]
  // Initial 1-sigma uncertainty of the guess it starts from.
  double init_position_std_m = 0.5;
  double init_velocity_std_m_s = 0.5;
  double init_tilt_std_rad = 0.1;
  double init_yaw_std_rad = 0.3;
  double init_gyro_bias_std_rad_s = 0.01;
  double init_accel_bias_std_m_s2 = 0.03;  // a calibrated accelerometer; in a hover tilt and bias are one (tilt ~ bias / g)
  // Innovation gate: a motion-capture sample whose NIS (4 dof) exceeds it is
  // not fused (counted); after gate_limit gated samples in a row the next one is.
  double gate_nis = 30.0;
  int gate_limit = 20;
  // quad-estimator restarted in flight publishes once its 1-sigma tilt and
  // velocity are below these (docs/estimation.md).
  double ready_tilt_std_rad = 0.02;
  double ready_velocity_std_m_s = 0.05;
};

// A waypoint the vehicle is at, at its time (scenario waypoints).
struct Waypoint {
  double t_s = 0.0;
  std::array<double, 3> position{0.0, 0.0, 0.0};  // [m]
  double yaw_rad = 0.0;
};

struct ScenarioParams {
  std::string name = "figure8";       // hover | square | figure8 | waypoints
  std::string waypoint_file;           // CSV or YAML, for name = waypoints: read into `waypoints` by the loader
  std::vector<Waypoint> waypoints;     // in time order (a recorded profile carries them inline)
  double duration_s = 50.0;
  std::array<double, 2> window_s{10.0, 50.0};
  bool disturbance = true;             // the scenario's Delta profile
  std::string extra_disturbance;       // added terms, e.g. "x:step:0.5:12; phi:sine:1:2"
  std::string random_drag = "auto";    // auto (on for figure8, paper scenario 2) | on | off
  double drag_redraw_s = 0.5;
  double kmax_trans = 0.25;            // [N s/m]
  double kmax_rot = 1e-3;              // [N m s^2]
  double takeoff_height_m = 5.0;
  double takeoff_time_s = 5.0;
};

struct ControllerParams {
  std::string attitude = "stntsmc";   // stntsmc | ntsmc | pid
  std::string position = "stntsmc";
  std::string form = "practical";     // paper | practical
  bool observer = true;               // use Delta-hat in the laws
  double latency_ms = 0.0;            // quadsim: modelled actuator-path latency
};

// The vehicle-ground link (docs/hosts-and-links.md; link.* in a profile,
// netem's syntax on the command line, components/common/link_model.hpp):
// what quadsim puts on measured_state and disturbance_estimate to the
// ground, and on attitude_setpoint back to the vehicle.
struct LinkParams {
  double delay_ms = 0.0;      // one-way, each direction [ms]
  double jitter_ms = 0.0;     // uniform in [-jitter, +jitter] around the delay [ms]
  double loss_percent = 0.0;  // each sample independently [%]
  bool active() const { return delay_ms > 0.0 || jitter_ms > 0.0 || loss_percent > 0.0; }
};

struct FailsafeParams {
  double cmd_timeout_ms = 20.0;       // no valid actuator_cmd for this long: failsafe
  // A shorter silence (a stalled attitude loop, a late command): after this
  // long the plant keeps the last command's collective thrust but damps the
  // body rates itself instead of holding its torque, which is one noisy sample
  // of a high-gain law (docs/fault-tolerance.md#failsafe). 0: hold the last command.
  double bridge_after_ms = 3.0;
  double hold_ms = 200.0;             // level and hold position this long, then descend
  double descent_rate_m_s = 0.5;      // bounded descent rate above land_height_m
  double land_rate_m_s = 0.25;        // descent rate below land_height_m (touch-down speed)
  double land_height_m = 1.0;         // [m] above the ground
  double tilt_max_deg = 20.0;         // tilt the position hold may command
  double attitude_wn_rad_s = 12.0;    // attitude loop natural frequency (zeta 0.8)
  double position_wn_rad_s = 1.2;     // horizontal position hold natural frequency (zeta 1)
  double vertical_gain_1_s = 2.0;     // vertical velocity loop gain [1/s]
  // The attitude controller's own degradation: a setpoint older than this
  // (plant time), or none valid, and it flies level at descent_rate_m_s.
  double setpoint_timeout_ms = 100.0;
};


struct RuntimeParams {
  int domain_id = 0;
  std::string qos_file;               // empty: deploy/qos/quad_qos.xml next to the binary's tree
  std::string participant_profile = "quad_participant";
  bool realtime = false;              // SCHED_FIFO + mlockall
  // Thread priorities by role (docs/realtime.md#scheduling), with realtime:
  int rt_priority = 80;               // the node's loop thread (SCHED_FIFO)
  int dds_priority = 70;              // every Fast DDS thread (event, receive, data-sharing listeners),
                                      // set before the participant exists so they inherit it; 0: SCHED_OTHER
  int housekeeping_priority = 5;      // health, status, logging (SCHED_FIFO, below everything else); 0: SCHED_OTHER
  // A loop drops to dds_priority once its input has missed this many releases
  // in a row, and comes back after starved_recover_releases with input in a
  // row (common/starvation_guard.hpp, docs/realtime.md#starved-inputs): on a CPU with
  // less to give than the loops need, the loops above their receive threads
  // kept the whole CPU and every input of the chain stopped (emulated: the
  // plant's commands 34-41 ms silent, a failsafe hold at nearly every one).
  // 0: never.
  int starved_after_releases = 2;
  int starved_recover_releases = 10;
  // Not a thread of ours: deploy/up.sh sets the kernel's ksoftirqd/N of every
  // CPU the stack uses to SCHED_FIFO this (deploy/softirq.sh; down.sh restores
  // it): UDP is delivered in that softirq, and as SCHED_OTHER it waited 14-23 ms
  // behind a busy loop, the whole chain silent meanwhile. 0: left alone.
  int softirq_priority = 70;          // the DDS receive threads' rank, whose packets it delivers
  // With realtime: PM QoS wake-latency request (/dev/cpu_dma_latency) [us];
  // -1 leaves the CPUs' idle states alone.
  int wake_latency_us = 0;
  // With realtime: the stack of every thread the process starts after (ours
  // and the library's) [KiB]; 0: the system's (8 MiB). mlockall locks a
  // stack whole, so at 8 MiB the stacks were most of a process's memory.
  int thread_stack_kib = 512;
  // CPU affinity of every thread of a node (components/common/cpu_list.hpp):
  // "" none, "last", or a list. Keeping the whole stack on one CPU makes every
  // hand-over between processes a same-CPU wake-up, no inter-processor
  // interrupt (figures in docs/realtime.md#placement).
  std::string cpus;
  // Per-component placement (placement.<component> in a profile): a CPU spec
  // that overrides `cpus` for that component's process; "" = `cpus`.
  std::map<std::string, std::string> placement;
  std::string trigger = "phased";     // phased | input | timer: how the 1 kHz chain after the plant is paced
  // trigger phased: every 1 kHz loop on its own timer, released at a fixed
  // offset inside the period of CLOCK_MONOTONIC (the clock every process
  // shares), so the chain's hand-overs are scheduled, not triggered (docs/realtime.md#chain-pacing). The plant at chain_phase_us into each period: the
  // kernel's scheduler tick fires on every CPU at once at whole multiples of
  // its period (4 ms at HZ 250, measured in /proc/timer_list), and a loop
  // released there waits for the tick's handler and softirqs first: the
  // plant at 0 was the loop latest against the probe under load. [us]
  int chain_phase_us = 100;
  // The others after the plant's release: [us after the plant's release]
  int sensors_release_us = 200;
  int observer_release_us = 500;   // also the estimator's (it reads the IMU)
  // The attitude 200 us after the observer: it takes this tick's estimate
  // (disturbance_estimate's p99 ~100-140 us), as quadsim's tick does, and
  // never waits behind the observer's step (released with it, at 500, its
  // period error p99 was 1.2-1.4x the probe's under load, 0.4x at 700); its
  // command still reaches the plant ~150 us before the next period.
  int attitude_release_us = 700;
  // The machine-stall probe's threads (one per CPU, FIFO 99, 18 us of work a
  // wake-up, p99 60) at this place of each ms; -1 (the default): its start
  // time's phase, a different one each run. The probe delays a loop released
  // just after it: in one traced flight it sat 24 us after the recorder's
  // release (whose wake-up then waited 34 us, median, behind it). Measured
  // (docs/timing.md#attribution, 2-3 flights each): at 550 the position
  // controller's and the trajectory's p99 fell (146 -> 48, 152 -> 105 us)
  // but the observer's rose (61 -> 91 us: 50 us after its release); at 90
  // the sensors' rose (49 -> 76). No place suits both CPUs' loops yet.
  // [us after the plant's release]
  int probe_release_us = -1;
  // (The position controller and the trajectory run on timers of their own,
  // aligned to their decimated sample's measured arrivals (common/
  // release_aligner.hpp), not to an offset: that would need the plant's tick
  // grid, which another host's clock does not give.)
  // With trigger input: the position controller and the trajectory take the
  // 1 kHz streams' samples of one plant tick in 5 (10) only, filtered at the
  // writer, and run on their arrival (docs/realtime.md#where-the-cpu-goes); false:
  // every sample, each on its own timer.
  bool decimate = true;
  // A controller node steps once per measurement that arrives, on nothing
  // else (no timer, no decimation filter): for quad-replay --lockstep, which
  // sends one recorded tick at a time and only the ticks to step.
  bool lockstep = false;
  // The plant ticks they take (tick % N == phase): the trajectory the first
  // of each 10, the position controller the one after it, so that the
  // reference of that tick has reached it (the two would otherwise race for
  // the same sample, and the position step lost half the time used a
  // reference 10 ms old; 1 kHz ticks).
  int trajectory_phase_ticks = 0;
  int position_phase_ticks = 1;
  // The position controller's and the trajectory's loops sleep to this long
  // before each release and spin the rest (PeriodicLoop::set_spin_lead): on
  // CPU 0, idle between their releases, a timer interrupt came late now and
  // then (docs/timing.md#attribution) and their period error was 1.3-1.7x the
  // probe's; 50 us a release is 1.5 % of a core for both. 0: sleep only.
  // The spin holds every thread below the loop on its CPU, its own receive
  // threads too: an input that arrives inside it is taken late (50 us: late
  // inputs ~2x; 150 us: ~30x, and the release aligner chased them), so the
  // lead stays short (docs/realtime.md#spin-lead: the variants measured). (The 1 kHz
  // chain's loops keep 0: within the probe's already; 30 us each, measured,
  // gained nothing for 4 points of CPU.) [us]
  int position_spin_us = 50;
  int trajectory_spin_us = 50;
  // From this long before each release the position controller's and the
  // trajectory's loops wait for their decimated input instead of a timer and
  // spin from its arrival to the release (PeriodicLoop::set_input_wake): the
  // input, ~100-200 us ahead of the release, wakes them, so a timer interrupt
  // the host delivers late (traced: 61 of 69 position starts over 100 us
  // late) no longer delays the tick; the spin lead is left for a release
  // whose input has not come. Costs the arrival-to-release time a release,
  // ~4 points of stack CPU for both (docs/realtime.md#input-wake). 0: the timer and
  // the spin lead only. [us]
  int position_input_wake_us = 250;
  int trajectory_input_wake_us = 250;
  // Their release goes this long after the 95th percentile of their decimated
  // input's arrival phases (common/release_aligner.hpp) [us].
  int release_margin_us = 100;
  // The recorder takes its samples in batches: its receive thread, having
  // handled a sample younger than a quarter of this, sleeps this long [ms]
  // while the next ones queue in its socket (docs/realtime.md#where-the-cpu-goes);
  // 0: a wake-up per sample. Not on any control path.
  double recorder_batch_ms = 4.0;
  // The recorder's 200 Hz loop (drain, metrics, file; 0.2-0.8 ms of CPU at a
  // time) released at this place of its 5 ms period; -1 (the default): its
  // start time's phase. A timer that expires inside such a burst was often
  // late (traced: p90 93-227 us against 20 in a burst under 100 us), so a
  // place ~1.2 ms from CPU 0's position and trajectory releases (~0.5 and
  // ~1.5 ms into it), e.g. 2620, is what to try; measured only together with
  // the probe's at 550 (recorder p99 417 us against 414 free).
  // [us after the plant's release]
  int recorder_release_us = -1;
  std::string instance;               // controller instance name
  int ownership_strength = 10;
  // A --standby instance launched by the deploy script publishes nothing on
  // the exclusive topics until its inputs have been complete for this long
  // [ms] (it steps its law all the while): the active's commands come first,
  // so a standby never owns a topic that the active is about to take (docs/fault-tolerance.md#swapping-laws). Not after a supervisor restart: rejoining as
  // standby, it may be the only controller left.
  int standby_grace_ms = 1000;
  // deploy/up.sh --standby sets standby_pair: every controller has a hot
  // partner, so a restarted controller (rejoining as standby) is not on the
  // recovery path. Its start-up (participant, discovery, matching) then runs
  // with its DDS threads at rejoin_dds_priority, below every flying thread, and
  // is raised to dds_priority once its inputs are live: at dds_priority it
  // delayed the new owner's deliveries by 15-24 ms (a failsafe hold 0.1 s after
  // a failover). Without a partner the restart is the recovery: full priority.
  bool standby_pair = false;
  int rejoin_dds_priority = 20;      // below the recorder (40, its DDS threads 30) too
  // DDS-Security (docs/security.md, runtime.security.*): certificates and
  // permissions made by deploy/security/make_certs.sh.
  bool security_enabled = false;
  std::string security_dir;           // "": $QUAD_SECURITY_DIR, else runs/security of the source tree
  std::string security_identity;      // "": the instance name (a row of deploy/security/access.table)
  std::string security_log_dir;       // Fast DDS's security log files; "": none
};

// The deploy supervisor (tools/supervise.cpp, docs/fault-tolerance.md#supervisor): how
// deploy/up.sh keeps each component's process running.
struct SupervisorParams {
  // supervisor.policy.<component>: always | on-failure | never. on-failure
  // restarts after a signal or a non-zero exit, except exit 2 (bad arguments or
  // profile: a restart would fail the same way). The plant stays down (a new
  // plant would be a new vehicle on the ground) and so does the recorder (a new
  // one would start a new file over the old), and so does a vehicle process
  // (quad-vehicle: its plant among its components).
  std::map<std::string, std::string> policy{{"plant", "never"},       {"vehicle", "never"},       {"sensors", "on-failure"}, {"estimator", "on-failure"},
                                            {"observer", "on-failure"}, {"attitude", "on-failure"},
                                            {"position", "on-failure"}, {"trajectory", "on-failure"},
                                            {"recorder", "never"},        {"probe", "on-failure"},
                                            {"bridge", "on-failure"},     {"fleet", "on-failure"}};
  int backoff_ms = 200;       // delay before the 2nd quick restart in a row, doubling; the 1st is immediate
  int backoff_max_ms = 3000;  // the doubling's cap
  double stable_s = 10.0;     // a run this long resets the back-off
  int restart_limit = 5;      // at most this many restarts within restart_window_s, then it stays down
  double restart_window_s = 60.0;
  // A restarted controller (attitude, position) rejoins as `standby` (ownership
  // strength 0: it owns the commands only when no other writer is alive, so it
  // never takes them back from a standby that has taken over) or `active`
  // (its configured strength).
  std::string rejoin = "standby";
};

// The netns deployment (deploy/up.sh --netns, docs/hosts-and-links.md#two-hosts-in-network-namespaces):
// the host each component's process runs on.
struct DeploymentParams {
  std::map<std::string, std::string> host{{"plant", "vehicle"},     {"sensors", "vehicle"},  {"estimator", "vehicle"}, {"observer", "vehicle"},
                                          {"attitude", "vehicle"},  {"probe", "vehicle"},    {"position", "ground"},
                                          {"trajectory", "ground"}, {"recorder", "ground"}, {"bridge", "ground"}};
};

// A fleet (docs/fleet.md): its vehicles, each a copy of this profile with its
// vehicle.name and vehicle.offset_m, and the bounds its flight is judged by.
struct FleetVehicle {
  std::string name;
  std::array<double, 2> offset_m{0.0, 0.0};  // [m]
  std::array<double, 2> start_m{0.0, 0.0};   // [m]; a profile that names none starts it at its offset
  std::string deployment;                    // vehicle.deployment of this vehicle ("": the profile's)
};
struct FleetParams {
  std::vector<FleetVehicle> vehicles;  // empty: one vehicle
  double spacing_m = 3.0;              // --vehicles N: a square grid at this spacing
  double min_separation_m = 1.0;       // two vehicles closer than this: a separation event, verdict "separation"
  double assemble_tolerance_m = 0.25;  // formation error under this: assembled
  // In flight (quad-fleet, docs/fleet.md#separation-failsafe): on a separation
  // event "hold" stops both vehicles' missions where they are; "report" only reports it.
  std::string separation_action = "hold";
  double monitor_hz = 50.0;            // quad-fleet's sampling of every vehicle's true_state
};

struct Profile {
  VehicleParams vehicle;
  Gains gains;
  ObserverParams observer;
  LimitParams limits;
  RateParams rates;
  SensorParams sensors;
  ScenarioParams scenario;
  ControllerParams controller;
  LinkParams link;
  FailsafeParams failsafe;
  RecoveryParams recovery;
  RuntimeParams runtime;
  SupervisorParams supervisor;
  DeploymentParams deployment;
  EstimatorParams estimator;
  FleetParams fleet;
  unsigned long seed = 1;
};

}  // namespace quad
