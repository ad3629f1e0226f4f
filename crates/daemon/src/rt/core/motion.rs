//! The moving desired pose in the core: the [`motion::Generator`] that makes `x_d` each
//! command cycle, and the motion inputs (waypoints, stop, streamed samples) applied between
//! cycles. Every input is logged as it is applied ([`EventKind::MotionInput`]) whether it is
//! taken or refused, so replay makes the same decisions at the same boundaries.
//!
//! A plan arrives as its waypoints, one input each (index 0 first); the last one starts it.
//! Time is counted in command cycles (sample times), never read from a clock.

use control::DesiredMotion;
use dq::DualQuaternion;
use motion::{Change, Generator, MAX_PLAN_WAYPOINTS, Refusal, Source, Twist, Waypoint};
use telemetry::{EventKind, MotionInput, MotionInputKind, motion_change};

use super::CycleCore;

/// A plan whose waypoints are arriving.
#[derive(Debug, Clone, Copy)]
pub(super) struct PlanBuffer {
    waypoints: [Waypoint; MAX_PLAN_WAYPOINTS],
    received: usize,
    count: usize,
    id: u32,
    source: u8,
    replace: bool,
}

impl Default for PlanBuffer {
    fn default() -> Self {
        Self {
            waypoints: [Waypoint {
                time: 0.0,
                pose: DualQuaternion::ONE,
            }; MAX_PLAN_WAYPOINTS],
            received: 0,
            count: 0,
            id: 0,
            source: 0,
            replace: false,
        }
    }
}

/// Why the core refused a motion input (counted; status names them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionRefusalKind {
    /// Not in command mode with the controller running (monitor mode, a fault, a shutdown).
    NotCommanding,
    /// Another motion runs.
    Busy,
    /// The stream was stopped and has not paused yet.
    StreamStopped,
    /// The plan or the sample does not fit the limits, or is malformed.
    Invalid,
}

/// The motion's counters and latest values, published every cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionCounters {
    /// [`motion::Activity`] code: 0 idle, 1 moving, 2 stopping, 3 streaming.
    pub activity: u8,
    /// [`Source::code`] of the running motion (0: none).
    pub source: u8,
    /// Plan id, or stream samples taken.
    pub id: u32,
    /// Time since the plan started, s.
    pub elapsed_s: f64,
    /// The plan's duration, s.
    pub duration_s: f64,
    /// Target translation, m, base frame.
    pub target_m: [f64; 3],
    /// Plans started.
    pub plans_started: u64,
    /// Plans that reached their last waypoint.
    pub plans_finished: u64,
    /// The id of the last plan that reached its last waypoint (0: none).
    pub last_finished: u32,
    /// Plans refused by the core (counted by the side thread's refusals too in status).
    pub plans_refused: u64,
    /// Motions ended by a fault.
    pub motions_faulted: u64,
    /// Streamed samples taken.
    pub samples_taken: u64,
    /// Samples refused: not commanding.
    pub samples_not_commanding: u64,
    /// Samples refused: a move or trajectory runs.
    pub samples_busy: u64,
    /// Samples refused: the stream was stopped and has not paused.
    pub samples_stopped: u64,
    /// Samples refused: not a unit pose, or a non-finite twist.
    pub samples_invalid: u64,
    /// The last refusal by the core (`None`: none yet) and the input's id.
    pub last_refusal: Option<(MotionRefusalKind, u32)>,
}

fn pose_of(v: &[f64; 8]) -> DualQuaternion {
    DualQuaternion::from_vec8(&dq::Vector8::from(*v))
}

fn twist_of(v: &[f64; 6]) -> Twist {
    Twist {
        angular: dq::Vector3::new(v[0], v[1], v[2]),
        linear: dq::Vector3::new(v[3], v[4], v[5]),
    }
}

impl CycleCore {
    /// True when the controller commands the arm (no hold, no shutdown).
    fn commanding(&self) -> bool {
        self.controller.is_some()
            && self.hold.is_none()
            && !self.shutting_down
            && self.supervisor.fault().is_none()
    }

    /// Applies one motion input between cycles (see the module doc) and logs it.
    pub(super) fn apply_motion(&mut self, input: MotionInput) {
        let after = self.cycles_processed;
        self.event(EventKind::MotionInput(MotionInput {
            after_cycles: after,
            ..input
        }));
        match input.kind {
            MotionInputKind::Waypoint => self.take_waypoint(&input),
            MotionInputKind::Stop => {
                if let Some(g) = self.generator.as_mut() {
                    g.stop();
                }
                self.plan = PlanBuffer::default();
            }
            MotionInputKind::StreamSample => self.take_sample(&input),
        }
        self.publish_motion();
    }

    fn take_waypoint(&mut self, input: &MotionInput) {
        let index = usize::from(input.index);
        let count = usize::from(input.count);
        if index == 0 {
            self.plan = PlanBuffer {
                count,
                id: input.id,
                source: input.source,
                replace: input.replace,
                ..PlanBuffer::default()
            };
        }
        let plan = &mut self.plan;
        // A waypoint out of order, or of another plan, spoils the plan (never reached by
        // what the side thread sends; a log edited by hand could).
        if plan.id != input.id || index != plan.received || count != plan.count || count == 0 {
            self.plan = PlanBuffer::default();
            self.refuse_plan(input, MotionRefusalKind::Invalid);
            return;
        }
        if let Some(slot) = plan.waypoints.get_mut(index) {
            *slot = Waypoint {
                time: input.time_s,
                pose: pose_of(&input.pose),
            };
        }
        plan.received += 1;
        if plan.received < plan.count {
            return;
        }
        let plan = std::mem::take(&mut self.plan);
        let source = Source::from_code(plan.source).unwrap_or(Source::Trajectory);
        if !self.commanding() {
            self.refuse_plan(input, MotionRefusalKind::NotCommanding);
            return;
        }
        let Some(generator) = self.generator.as_mut() else {
            self.refuse_plan(input, MotionRefusalKind::NotCommanding);
            return;
        };
        let waypoints = plan.waypoints.get(..plan.count).unwrap_or(&[]);
        match generator.start_plan(waypoints, source, plan.id, plan.replace) {
            // Replacing a motion that moves: it starts when the brake ends
            // (`Change::Started`).
            Ok(()) if generator.status().activity == motion::Activity::Moving => {
                self.plan_started(source.code(), plan.id);
            }
            Ok(()) => {}
            Err(Refusal::Busy { .. }) => self.refuse_plan(input, MotionRefusalKind::Busy),
            Err(_) => self.refuse_plan(input, MotionRefusalKind::Invalid),
        }
    }

    fn plan_started(&mut self, source: u8, id: u32) {
        self.counters.motion.plans_started += 1;
        self.event(EventKind::Motion {
            change: motion_change::STARTED,
            source,
            id,
        });
    }

    fn refuse_plan(&mut self, input: &MotionInput, kind: MotionRefusalKind) {
        self.counters.motion.plans_refused += 1;
        self.counters.motion.last_refusal = Some((kind, input.id));
        self.event(EventKind::Motion {
            change: motion_change::REFUSED,
            source: input.source,
            id: input.id,
        });
    }

    fn take_sample(&mut self, input: &MotionInput) {
        let commanding = self.commanding();
        let m = &mut self.counters.motion;
        let Some(generator) = self.generator.as_mut().filter(|_| commanding) else {
            m.samples_not_commanding += 1;
            m.last_refusal = Some((MotionRefusalKind::NotCommanding, input.id));
            return;
        };
        let was_streaming = generator.status().source == Some(Source::Stream);
        let twist = input.twist.map(|t| twist_of(&t));
        match generator.stream_sample(&pose_of(&input.pose), twist.as_ref()) {
            Ok(()) => {
                m.samples_taken += 1;
                if !was_streaming {
                    self.event(EventKind::Motion {
                        change: motion_change::STARTED,
                        source: Source::Stream.code(),
                        id: 0,
                    });
                }
            }
            Err(e) => {
                let kind = match e {
                    Refusal::Busy { .. } => {
                        m.samples_busy += 1;
                        MotionRefusalKind::Busy
                    }
                    Refusal::StreamStopped { .. } => {
                        m.samples_stopped += 1;
                        MotionRefusalKind::StreamStopped
                    }
                    Refusal::Plan(_) => {
                        m.samples_invalid += 1;
                        MotionRefusalKind::Invalid
                    }
                };
                m.last_refusal = Some((kind, input.id));
            }
        }
    }

    /// The desired motion of this command cycle: `None` while the generator is at rest (the
    /// controller's constant-`x_d` step runs, bit for bit as before motions existed).
    pub(super) fn next_desired(&mut self, dt: f64) -> Option<DesiredMotion> {
        let generator = self.generator.as_mut()?;
        if generator.is_idle() {
            // At rest the step only counts the pause a stopped stream owes; the controller's
            // constant-x_d step runs.
            let _ = generator.step(dt);
            return None;
        }
        let (desired, change) = match generator.step(dt) {
            Ok(step) => step,
            // dt is the validated sample time: never reached.
            Err(_) => return None,
        };
        let source = generator.status().source.map_or(0, Source::code);
        self.x_d = Some(desired.x);
        match change {
            None => {}
            Some(Change::Started(id)) => {
                let source = self.generator.as_ref().and_then(|g| g.status().source);
                self.plan_started(source.map_or(0, Source::code), id);
            }
            Some(Change::Refused(id, _)) => {
                self.counters.motion.plans_refused += 1;
                self.counters.motion.last_refusal = Some((MotionRefusalKind::Invalid, id));
                self.event(EventKind::Motion {
                    change: motion_change::REFUSED,
                    source,
                    id,
                });
            }
            Some(Change::Finished(id)) => {
                self.counters.motion.plans_finished += 1;
                self.counters.motion.last_finished = id;
                self.event(EventKind::Motion {
                    change: motion_change::FINISHED,
                    source,
                    id,
                });
            }
            Some(Change::StreamSilent) => self.event(EventKind::Motion {
                change: motion_change::STREAM_SILENT,
                source: Source::Stream.code(),
                id: 0,
            }),
            Some(Change::AtRest) => self.event(EventKind::Motion {
                change: motion_change::AT_REST,
                source,
                id: 0,
            }),
        }
        self.publish_motion();
        Some(DesiredMotion {
            x: desired.x,
            x_dot: desired.x_dot,
            x_ddot: desired.x_ddot,
        })
    }

    /// A fault: the motion ends at once (the hold starts where the arm is; `clear-fault`
    /// never resumes it), a queued plan is dropped.
    pub(super) fn halt_motion(&mut self) {
        self.plan = PlanBuffer::default();
        let Some(generator) = self.generator.as_mut() else {
            return;
        };
        let status = generator.status();
        generator.halt();
        if status.source.is_some() {
            self.counters.motion.motions_faulted += 1;
            self.event(EventKind::Motion {
                change: motion_change::FAULTED,
                source: status.source.map_or(0, Source::code),
                id: status.id,
            });
        }
        self.publish_motion();
    }

    /// Command mode (re)starts with `x_d`: the generator at rest there.
    pub(super) fn reset_motion(&mut self, x_d: &DualQuaternion) {
        let settings = self.settings.config.motion.generator();
        match self.generator.as_mut() {
            Some(g) => {
                let _ = g.reset(x_d);
            }
            None => self.generator = Generator::at_rest(x_d, &settings).ok(),
        }
        self.publish_motion();
    }

    fn publish_motion(&mut self) {
        let Some(g) = self.generator.as_ref() else {
            return;
        };
        let s = g.status();
        let m = &mut self.counters.motion;
        m.activity = match s.activity {
            motion::Activity::Idle => 0,
            motion::Activity::Moving => 1,
            motion::Activity::Stopping => 2,
            motion::Activity::Streaming => 3,
        };
        m.source = s.source.map_or(0, Source::code);
        m.id = s.id;
        m.elapsed_s = s.elapsed_s;
        m.duration_s = s.duration_s;
        let t = s.target.translation();
        m.target_m = [t.x, t.y, t.z];
    }
}
