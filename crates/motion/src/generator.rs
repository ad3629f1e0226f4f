//! The desired pose of a running controller, whichever source moves it: a move or a
//! trajectory (a [`Trajectory`] from the current desired pose), a stream (a [`StreamFilter`]
//! following the newest sample), or nothing (at rest). One source at a time; a stop brakes
//! whichever is running within the acceleration limits.
//!
//! The generator counts time in the steps it is given (`dt`, the robot's sample time), never
//! from a clock, so the same inputs at the same steps give the same poses bit for bit (the
//! daemon's replay relies on it). `Copy` and fixed-size; [`Generator::step`] allocates
//! nothing.
//!
//! Streams: a sample is taken while the generator is at rest or already streaming. After a
//! [`stop`](Generator::stop) or a [`halt`](Generator::halt), samples are refused until the
//! stream has been silent for its timeout, so a stream that never paused cannot take the arm
//! back from the operator who stopped it. A stream that goes silent for the timeout brakes to
//! rest.

use dq::DualQuaternion;

use crate::desired::{Desired, Twist};
use crate::error::MotionError;
use crate::filter::{FilterMode, StreamFilter};
use crate::limits::Limits;
use crate::trajectory::{Trajectory, Waypoint};

/// Waypoints a plan may have, the start (the current desired pose) included.
pub const MAX_PLAN_WAYPOINTS: usize = 64;

/// Where a motion comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `move`: one segment.
    Move,
    /// `trajectory`: several waypoints.
    Trajectory,
    /// Streamed samples.
    Stream,
}

impl Source {
    /// Wire code (logs, status).
    pub fn code(self) -> u8 {
        match self {
            Self::Move => 1,
            Self::Trajectory => 2,
            Self::Stream => 3,
        }
    }

    /// The source of a wire code.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Self::Move),
            2 => Some(Self::Trajectory),
            3 => Some(Self::Stream),
            _ => None,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Move => "move",
            Self::Trajectory => "trajectory",
            Self::Stream => "stream",
        }
    }
}

/// What the generator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activity {
    /// At rest at its pose.
    Idle,
    /// Following a move or a trajectory.
    Moving,
    /// Braking to rest (a stop, a replaced motion, a stream that went silent).
    Stopping,
    /// Following a stream.
    Streaming,
}

impl Activity {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::Moving => "moving",
            Self::Stopping => "stopping",
            Self::Streaming => "streaming",
        }
    }
}

/// Why a plan or a sample was not taken.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// Another motion is running and the new one does not replace it.
    #[error("another motion ({running}) is running")]
    Busy {
        /// The running motion's source name.
        running: &'static str,
    },
    /// A stop or a fault ended the stream; it is taken again after a pause of its timeout.
    #[error("the stream was stopped; it is taken again after a pause of {timeout_s} s")]
    StreamStopped {
        /// The pause needed, s.
        timeout_s: f64,
    },
    /// The plan does not satisfy the limits (or is malformed).
    #[error("{0}")]
    Plan(MotionError),
}

/// What a step changed, for the log and the operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    /// A plan queued behind a stop started (its id).
    Started(u32),
    /// A queued plan could not start from where the stop ended (its id and why).
    Refused(u32, MotionError),
    /// A move or trajectory reached its last waypoint (its id).
    Finished(u32),
    /// The stream has been silent for its timeout: braking.
    StreamSilent,
    /// Braking ended: at rest.
    AtRest,
}

/// A plan waiting for a stop to end (a replacing motion).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Queued {
    /// Absolute waypoints, times from the plan's start (NaN: from the limits).
    waypoints: [Waypoint; MAX_PLAN_WAYPOINTS],
    count: usize,
    source: Source,
    id: u32,
}

// Inline by design (`Copy`, no heap in the RT thread): every variant lives in the same slot.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Idle,
    Planned {
        plan: Trajectory<MAX_PLAN_WAYPOINTS>,
        /// Time since the plan started, s (steps × dt).
        t: f64,
        source: Source,
        id: u32,
    },
    Braking {
        filter: StreamFilter,
        next: Option<Queued>,
    },
    Streaming {
        filter: StreamFilter,
    },
}

/// Settings of a [`Generator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneratorSettings {
    /// Speed and acceleration limits of `x_d`.
    pub limits: Limits,
    /// Natural frequency of the stream follower, rad/s.
    pub natural_frequency: f64,
    /// A stream silent this long brakes to rest, s.
    pub stream_timeout_s: f64,
}

/// The motion status, for status and logs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionStatus {
    /// What the generator does.
    pub activity: Activity,
    /// The source of the running (or braking) motion; `None` at rest.
    pub source: Option<Source>,
    /// Its id (plans) or the count of samples taken (streams).
    pub id: u32,
    /// Time since the plan started, s (0 otherwise).
    pub elapsed_s: f64,
    /// The plan's duration, s (0 otherwise).
    pub duration_s: f64,
    /// The plan's last waypoint, or the stream's newest target; the pose at rest otherwise.
    pub target: DualQuaternion,
}

/// The desired pose and its source; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Generator {
    settings: GeneratorSettings,
    state: State,
    desired: Desired,
    /// Source of the motion a `Braking` state stops.
    braking_source: Option<Source>,
    /// Samples are refused until the stream has been silent for its timeout.
    stream_blocked: bool,
    /// Time since the last stream sample, s.
    since_sample_s: f64,
    /// Stream samples taken.
    samples_taken: u32,
}

impl Generator {
    /// At rest at `x` (unit, base frame).
    ///
    /// # Errors
    /// Invalid limits or follower parameters, a stream timeout that is not finite and
    /// positive, a pose that is not unit.
    pub fn at_rest(x: &DualQuaternion, settings: &GeneratorSettings) -> Result<Self, MotionError> {
        // Validates the limits, the natural frequency and the pose.
        StreamFilter::at_rest(x, &settings.limits, settings.natural_frequency)?;
        if !(settings.stream_timeout_s.is_finite() && settings.stream_timeout_s > 0.0) {
            return Err(MotionError::InvalidParameter {
                what: "stream timeout (s)",
                value: settings.stream_timeout_s,
            });
        }
        Ok(Self {
            settings: *settings,
            state: State::Idle,
            desired: Desired::at_rest(*x),
            braking_source: None,
            stream_blocked: false,
            since_sample_s: f64::INFINITY,
            samples_taken: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &GeneratorSettings {
        &self.settings
    }

    /// The desired pose of the last step (at rest: the pose held).
    pub fn desired(&self) -> &Desired {
        &self.desired
    }

    /// True at rest with no motion running or braking.
    pub fn is_idle(&self) -> bool {
        matches!(self.state, State::Idle)
    }

    /// Starts a plan through `waypoints` (absolute poses, base frame; times from the plan's
    /// start, all NaN for the shortest times the limits allow) from the current desired pose.
    /// A running motion is refused unless `replace`; replaced, it brakes to rest first and
    /// the plan starts from there (refused then if it no longer fits: [`Change::Refused`]).
    ///
    /// # Errors
    /// [`Refusal::Busy`], [`Refusal::Plan`] (count, poses, times, limits); nothing changes.
    pub fn start_plan(
        &mut self,
        waypoints: &[Waypoint],
        source: Source,
        id: u32,
        replace: bool,
    ) -> Result<(), Refusal> {
        if waypoints.is_empty() || waypoints.len() >= MAX_PLAN_WAYPOINTS {
            return Err(Refusal::Plan(MotionError::WaypointCount {
                count: waypoints.len() + 1,
                capacity: MAX_PLAN_WAYPOINTS,
            }));
        }
        let running = self.running_source();
        if let Some(running) = running
            && !replace
        {
            return Err(Refusal::Busy {
                running: running.name(),
            });
        }
        let mut queued = Queued {
            waypoints: [Waypoint {
                time: 0.0,
                pose: self.desired.x,
            }; MAX_PLAN_WAYPOINTS],
            count: waypoints.len(),
            source,
            id,
        };
        queued.waypoints[..waypoints.len()].copy_from_slice(waypoints);
        if self.is_at_rest_now() {
            let plan = self.plan_from_here(&queued).map_err(Refusal::Plan)?;
            if running == Some(Source::Stream) {
                self.stream_blocked = true;
            }
            self.begin(plan, source, id);
            return Ok(());
        }
        // Moving: check the plan from here now (so an unusable one is refused at once),
        // start it from where the brake ends.
        self.plan_from_here(&queued).map_err(Refusal::Plan)?;
        if running == Some(Source::Stream) || self.since_sample_s < self.timeout() {
            // A replaced stream that goes on sending must not take the arm back after.
            self.stream_blocked = true;
        }
        self.brake(Some(queued));
        Ok(())
    }

    /// A streamed sample: the newest target (unit, base frame) with its twist if the sender
    /// gave one.
    ///
    /// # Errors
    /// [`Refusal::Busy`] while a move or trajectory runs (or brakes to start one),
    /// [`Refusal::StreamStopped`] after a stop until the stream pauses, [`Refusal::Plan`]
    /// for a pose that is not unit or a non-finite twist.
    pub fn stream_sample(
        &mut self,
        target: &DualQuaternion,
        twist: Option<&Twist>,
    ) -> Result<(), Refusal> {
        if self.stream_blocked {
            // Every sample restarts the pause the stream owes.
            self.since_sample_s = 0.0;
            return Err(Refusal::StreamStopped {
                timeout_s: self.settings.stream_timeout_s,
            });
        }
        let zero = Twist::zero();
        let twist = twist.unwrap_or(&zero);
        match &mut self.state {
            State::Streaming { filter } => {
                filter
                    .set_target_moving(target, twist)
                    .map_err(Refusal::Plan)?;
            }
            State::Idle
            | State::Braking {
                next: None,
                filter: _,
            } if self.braking_source.is_none_or(|s| s == Source::Stream) => {
                let mut filter = StreamFilter::from_desired(
                    &self.desired,
                    &self.settings.limits,
                    self.settings.natural_frequency,
                )
                .map_err(Refusal::Plan)?;
                filter
                    .set_target_moving(target, twist)
                    .map_err(Refusal::Plan)?;
                self.state = State::Streaming { filter };
                self.braking_source = None;
            }
            _ => {
                return Err(Refusal::Busy {
                    running: self.running_source().map_or("stop", Source::name),
                });
            }
        }
        self.since_sample_s = 0.0;
        self.samples_taken = self.samples_taken.wrapping_add(1);
        Ok(())
    }

    /// Brakes whatever runs to rest within the acceleration limits and drops a queued plan;
    /// a stream is refused until it pauses.
    pub fn stop(&mut self) {
        if matches!(self.state, State::Streaming { .. }) || self.since_sample_s < self.timeout() {
            self.stream_blocked = true;
        }
        if !self.is_idle() {
            self.brake(None);
        }
    }

    /// Ends any motion at once, at rest at the current desired pose (a fault: the arm is
    /// held by other means, the motion must not go on after it); a stream is refused until
    /// it pauses.
    pub fn halt(&mut self) {
        self.stream_blocked |=
            matches!(self.state, State::Streaming { .. }) || self.since_sample_s < self.timeout();
        self.state = State::Idle;
        self.braking_source = None;
        self.desired = Desired::at_rest(self.desired.x);
    }

    /// Puts the generator at rest at `x` (a new start of command mode with `x` as the
    /// desired pose), keeping the stream block.
    ///
    /// # Errors
    /// A pose that is not unit; nothing changes.
    pub fn reset(&mut self, x: &DualQuaternion) -> Result<(), MotionError> {
        let settings = self.settings;
        let fresh = Self::at_rest(x, &settings)?;
        *self = Self {
            stream_blocked: self.stream_blocked,
            since_sample_s: self.since_sample_s,
            samples_taken: self.samples_taken,
            ..fresh
        };
        Ok(())
    }

    /// Advances by `dt` (s, the sample time) and returns the desired pose at the end of the
    /// step, with what changed.
    ///
    /// # Errors
    /// [`MotionError::InvalidParameter`] for a `dt` that is not finite and positive (nothing
    /// changes then).
    pub fn step(&mut self, dt: f64) -> Result<(Desired, Option<Change>), MotionError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(MotionError::InvalidParameter {
                what: "generator step (s)",
                value: dt,
            });
        }
        self.since_sample_s += dt;
        if self.stream_blocked && self.since_sample_s >= self.timeout() {
            self.stream_blocked = false;
        }
        let mut change = None;
        match &mut self.state {
            State::Idle => {}
            State::Planned { plan, t, id, .. } => {
                *t += dt;
                self.desired = plan.evaluate(*t);
                if *t >= plan.end_time() {
                    change = Some(Change::Finished(*id));
                    self.desired = Desired::at_rest(self.desired.x);
                    self.state = State::Idle;
                }
            }
            State::Streaming { filter } => {
                if self.since_sample_s >= self.settings.stream_timeout_s
                    && filter.mode() == FilterMode::Following
                {
                    filter.stop();
                    change = Some(Change::StreamSilent);
                }
                self.desired = filter.step(dt)?;
                if filter.mode() == FilterMode::Stopping && filter.is_at_rest() {
                    self.state = State::Idle;
                    self.desired = Desired::at_rest(self.desired.x);
                    change = change.or(Some(Change::AtRest));
                }
            }
            State::Braking { filter, next } => {
                self.desired = filter.step(dt)?;
                if filter.is_at_rest() {
                    let queued = *next;
                    self.desired = Desired::at_rest(self.desired.x);
                    self.state = State::Idle;
                    self.braking_source = None;
                    change = Some(match queued {
                        None => Change::AtRest,
                        Some(q) => match self.plan_from_here(&q) {
                            Ok(plan) => {
                                self.begin(plan, q.source, q.id);
                                Change::Started(q.id)
                            }
                            Err(e) => Change::Refused(q.id, e),
                        },
                    });
                }
            }
        }
        Ok((self.desired, change))
    }

    /// The status now.
    pub fn status(&self) -> MotionStatus {
        let mut s = MotionStatus {
            activity: Activity::Idle,
            source: None,
            id: 0,
            elapsed_s: 0.0,
            duration_s: 0.0,
            target: self.desired.x,
        };
        match &self.state {
            State::Idle => {}
            State::Planned {
                plan,
                t,
                source,
                id,
            } => {
                s.activity = Activity::Moving;
                s.source = Some(*source);
                s.id = *id;
                s.elapsed_s = *t;
                s.duration_s = plan.end_time();
                s.target = plan.segments().last().map_or(self.desired.x, |g| g.end());
            }
            State::Streaming { filter } => {
                s.activity = if filter.mode() == FilterMode::Stopping {
                    Activity::Stopping
                } else {
                    Activity::Streaming
                };
                s.source = Some(Source::Stream);
                s.id = self.samples_taken;
                s.target = filter.target();
            }
            State::Braking { next, .. } => {
                s.activity = Activity::Stopping;
                s.source = self.braking_source;
                if let Some(q) = next {
                    s.id = q.id;
                }
            }
        }
        s
    }

    fn timeout(&self) -> f64 {
        self.settings.stream_timeout_s
    }

    /// The source of the motion running (or braking toward a queued plan); `None` at rest
    /// or braking with nothing queued.
    fn running_source(&self) -> Option<Source> {
        match &self.state {
            State::Idle => None,
            State::Planned { source, .. } => Some(*source),
            State::Streaming { filter } if filter.mode() == FilterMode::Following => {
                Some(Source::Stream)
            }
            State::Streaming { .. } => None,
            State::Braking { next, .. } => next.map(|q| q.source),
        }
    }

    /// True when the desired pose is at rest (velocity exactly zero).
    fn is_at_rest_now(&self) -> bool {
        self.desired.twist == Twist::zero()
    }

    fn plan_from_here(&self, q: &Queued) -> Result<Trajectory<MAX_PLAN_WAYPOINTS>, MotionError> {
        let mut all = [Waypoint {
            time: 0.0,
            pose: self.desired.x,
        }; MAX_PLAN_WAYPOINTS];
        all[1..=q.count].copy_from_slice(&q.waypoints[..q.count]);
        let all = &all[..=q.count];
        if all[1..].iter().all(|w| w.time.is_nan()) {
            let mut poses = [self.desired.x; MAX_PLAN_WAYPOINTS];
            for (slot, w) in poses.iter_mut().zip(all) {
                *slot = w.pose;
            }
            Trajectory::from_limits(&poses[..all.len()], &self.settings.limits)
        } else {
            Trajectory::timed(all, &self.settings.limits)
        }
    }

    fn begin(&mut self, plan: Trajectory<MAX_PLAN_WAYPOINTS>, source: Source, id: u32) {
        self.state = State::Planned {
            plan,
            t: 0.0,
            source,
            id,
        };
        self.braking_source = None;
    }

    /// Brakes from the current desired motion, then starts `next` (if any).
    fn brake(&mut self, next: Option<Queued>) {
        let source = self.running_source().or(self.braking_source);
        // Validated at construction: the limits and the natural frequency are usable.
        if let Ok(mut filter) = StreamFilter::from_desired(
            &self.desired,
            &self.settings.limits,
            self.settings.natural_frequency,
        ) {
            filter.stop();
            self.state = State::Braking { filter, next };
            self.braking_source = source;
        }
    }
}
