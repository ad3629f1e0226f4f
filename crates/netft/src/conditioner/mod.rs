//! Wrench conditioning: raw RDT records to a clean wrench at the tool point, once per cycle.
//!
//! # Frames
//! * **S** — the sensing frame of the Net F/T (with `cfgtfx` all zero), the frame of the counts.
//! * **T** — the tool/flange frame the output is given in; the sensor sits at `p_TS` with axes
//!   `R_TS` in it ([`SensorMount`]). Output torque is about T's origin.
//! * **B** — the base frame gravity is given in. `step` takes `R_BT`, the orientation of T in
//!   B (forward kinematics to the flange); the sensor orientation is `R_BS = R_BT·R_TS`.
//!
//! # Pipeline (per `step`)
//! 1. New sample? `None`, or the same `(rdt_sequence, ft_sequence)` as last time, holds the
//!    previous raw sample; `stale_after_cycles` such cycles in a row latch [`ConditionFault::Stale`].
//! 2. New samples only: status word (saturation → `Saturated`, other errors → `DeviceError`;
//!    a latched monitor condition alone passes), counts → N / N·m in S, and the over-range
//!    check of every raw axis against `over_range_ratio × cfgmr`.
//! 3. Tool gravity in S at the current pose: `g(R) = (m·R_BSᵀ·g_B, c × m·R_BSᵀ·g_B)`.
//! 4. Compensation in S: `w_c = w_raw − bias − g(R)`.
//! 5. Frame change to T (wrench adjoint), 6. low-pass filter, 7. deadband, 8. finite check.
//!
//! # Tare
//! [`WrenchConditioner::request_tare`] averages the next `samples` *new* samples (the robot
//! should be still). With [`TareTool::Attached`] it stores `bias = mean(w_raw − g(R_k))`, which is
//! the sensor offset alone: taring captures offset + tool gravity at the tare pose, and because
//! `g(R_tare)` is taken out at tare time, later cycles subtract only the change of tool gravity,
//! `w_c = w_raw − mean(w_raw)_tare − (g(R) − g(R_tare))` (the "tared with tool" case). With
//! [`TareTool::Detached`] (tool not yet mounted) `bias = mean(w_raw)` and the full `g(R)` is
//! subtracted afterwards. Until the first tare the bias is zero. While taring, outputs use the
//! previous bias; when the tare completes the filter is re-initialised to the new value.
//!
//! # Real-time contract
//! `step` is allocation-free, lock-free, bounded, never panics on any input; all state is `Copy`.

mod config;
pub mod filter;
pub mod gravity;

pub use config::{Axis, ConditionFault, ConditionerConfig, Deadband, DeadbandMode};
use dq::types::Matrix3;
use filter::LowPass6;
pub use gravity::{GRAVITY_Z_UP, SensorMount, ToolLoad};
use nalgebra::Rotation3;

use crate::error::Result;
use crate::status::StatusClass;
use crate::wire::RdtRecord;
use crate::wrench::Wrench;

/// Whether the tool was on the sensor when a tare is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TareTool {
    /// The configured tool is mounted: its gravity at the tare poses is part of the average.
    Attached,
    /// Nothing is mounted: the average is the sensor offset alone.
    Detached,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct TareInProgress {
    tool: TareTool,
    target: u32,
    taken: u32,
    sum: [f64; 6],
}

/// Counters and flags for monitoring; not faults.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ConditionerStats {
    /// New samples processed.
    pub new_samples: u64,
    /// Cycles that reused the previous sample.
    pub held_cycles: u64,
    /// Tares completed.
    pub tares: u64,
    /// Status word of the last new sample.
    pub last_status: u32,
    /// Whether the last new sample had only the monitor-condition latch set.
    pub monitor_latched: bool,
}

/// The per-cycle conditioner (see the module doc). `Copy`, no heap.
#[derive(Debug, Clone, Copy)]
pub struct WrenchConditioner {
    config: ConditionerConfig,
    rated_limit: [f64; 6],
    sensor_in_tool: Matrix3,
    bias: Wrench,
    tare: Option<TareInProgress>,
    filter: Option<LowPass6>,
    filter_needs_init: bool,
    /// Output of the filter stage last cycle (before the deadband), to seed a new filter.
    last_filtered: Option<[f64; 6]>,
    /// The next filter built starts from `last_filtered` (after a live change of cutoff).
    seed_from_last: bool,
    last_raw: Option<Wrench>,
    last_id: Option<(u32, u32)>,
    cycles_without_sample: u32,
    fault: Option<ConditionFault>,
    stats: ConditionerStats,
}

impl WrenchConditioner {
    /// Validates `config` and builds a conditioner with zero bias.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`](crate::Error::InvalidConfig) naming the bad field.
    pub fn new(config: ConditionerConfig) -> Result<Self> {
        config.validate()?;
        let rated = config.calibration.rated_range_si();
        let mut rated_limit = [0.0; 6];
        for (limit, range) in rated_limit.iter_mut().zip(rated) {
            *limit = range * config.over_range_ratio;
        }
        Ok(Self {
            rated_limit,
            sensor_in_tool: *config.mount.rotation.matrix(),
            config,
            bias: Wrench::zero(),
            tare: None,
            filter: None,
            filter_needs_init: true,
            last_filtered: None,
            seed_from_last: false,
            last_raw: None,
            last_id: None,
            cycles_without_sample: 0,
            fault: None,
            stats: ConditionerStats::default(),
        })
    }

    /// The configuration in use.
    #[must_use]
    pub const fn config(&self) -> &ConditionerConfig {
        &self.config
    }

    /// Current bias (sensor offset) in S \[N, N·m\].
    #[must_use]
    pub const fn bias(&self) -> Wrench {
        self.bias
    }

    /// Sets the bias directly (e.g. restored from a previous session), in S.
    pub fn set_bias(&mut self, bias: Wrench) {
        self.bias = bias;
        self.filter_needs_init = true;
    }

    /// Records that the device-side bias (RDT `0x0042`) was applied with the tool attached at
    /// tool orientation `tool_in_base` (`R_BT`): the box then reports `w − w(tare)`, so the
    /// bias becomes `−g(R_tare)` and later cycles subtract only the change of tool gravity.
    pub fn note_device_bias(&mut self, tool_in_base: &Rotation3<f64>) {
        self.bias = self.tool_gravity(tool_in_base) * -1.0;
        self.filter_needs_init = true;
    }

    /// Changes the low-pass cutoff and the deadband while running (a live reload). A new
    /// filter starts from the last filtered value, so the output does not step when the
    /// cutoff changes (turning the filter off passes the raw value from the next cycle).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`](crate::Error::InvalidConfig) naming the bad field; nothing is
    /// changed then.
    pub fn set_filtering(
        &mut self,
        low_pass_cutoff_hz: Option<f64>,
        deadband: Option<Deadband>,
    ) -> Result<()> {
        let mut config = self.config;
        config.low_pass_cutoff_hz = low_pass_cutoff_hz;
        config.deadband = deadband;
        config.validate()?;
        if config.low_pass_cutoff_hz != self.config.low_pass_cutoff_hz {
            self.filter = None;
            self.seed_from_last = true;
        }
        self.config = config;
        Ok(())
    }

    /// Starts averaging the next `samples` new samples (>= 1; 0 is treated as 1).
    pub fn request_tare(&mut self, samples: u32, tool: TareTool) {
        self.tare = Some(TareInProgress {
            tool,
            target: samples.max(1),
            taken: 0,
            sum: [0.0; 6],
        });
    }

    /// Abandons a tare in progress.
    pub fn cancel_tare(&mut self) {
        self.tare = None;
    }

    /// `Some((taken, target))` while a tare is in progress.
    #[must_use]
    pub fn tare_progress(&self) -> Option<(u32, u32)> {
        self.tare.map(|t| (t.taken, t.target))
    }

    /// The latched fault, if any.
    #[must_use]
    pub const fn fault(&self) -> Option<ConditionFault> {
        self.fault
    }

    /// Clears a latched fault (an operator action). The filter restarts from the next value.
    pub fn clear_fault(&mut self) {
        self.fault = None;
        self.cycles_without_sample = 0;
        self.filter_needs_init = true;
    }

    /// Counters for monitoring.
    #[must_use]
    pub const fn stats(&self) -> ConditionerStats {
        self.stats
    }

    /// Tool gravity wrench in S for tool orientation `R_BT`.
    #[must_use]
    pub fn tool_gravity(&self, tool_in_base: &Rotation3<f64>) -> Wrench {
        let sensor_in_base = tool_in_base.matrix() * self.sensor_in_tool;
        self.config
            .tool
            .gravity_wrench(&sensor_in_base, &self.config.gravity_in_base)
    }

    /// One control cycle.
    ///
    /// # Arguments
    /// * `sample` — the newest record received this cycle, or `None`. Passing the same record
    ///   again counts as no new sample.
    /// * `tool_in_base` — `R_BT`, orientation of the output frame T in the base frame B.
    /// * `dt` — control cycle \[s\], > 0 (the filter's sample time).
    ///
    /// # Return
    /// The wrench at T's origin in T's axes \[N, N·m\].
    ///
    /// # Errors
    /// A [`ConditionFault`]; all but `NoSample` latch until [`Self::clear_fault`].
    pub fn step(
        &mut self,
        sample: Option<&RdtRecord>,
        tool_in_base: &Rotation3<f64>,
        dt: f64,
    ) -> core::result::Result<Wrench, ConditionFault> {
        let is_new = sample.filter(|r| self.last_id != Some((r.rdt_sequence, r.ft_sequence)));
        let new_raw = match is_new {
            Some(record) => {
                self.last_id = Some((record.rdt_sequence, record.ft_sequence));
                self.cycles_without_sample = 0;
                self.stats.new_samples += 1;
                let raw = self.config.calibration.counts_to_wrench(&record.counts);
                if let Err(fault) = self.check_sample(record, &raw) {
                    // A rejected sample is never held: after clear_fault the next output
                    // needs a good sample.
                    self.last_raw = None;
                    return Err(self.latch(fault));
                }
                self.last_raw = Some(raw);
                Some(raw)
            }
            None => {
                self.stats.held_cycles += 1;
                self.cycles_without_sample = self.cycles_without_sample.saturating_add(1);
                None
            }
        };
        if let Some(fault) = self.fault {
            return Err(fault);
        }
        let Some(raw) = self.last_raw else {
            return Err(ConditionFault::NoSample);
        };
        if self.cycles_without_sample >= self.config.stale_after_cycles {
            return Err(self.latch(ConditionFault::Stale {
                cycles: self.cycles_without_sample,
            }));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(self.latch(ConditionFault::BadSampleTime { dt }));
        }

        let gravity = self.tool_gravity(tool_in_base);
        if let Some(raw) = new_raw {
            self.accumulate_tare(&raw, &gravity);
        }
        let compensated = raw - self.bias - gravity;
        let in_tool = self.config.mount.sensor_to_tool(&compensated).to_array();
        let filtered = match self.filter_step(&in_tool, dt) {
            Some(filtered) => filtered,
            None => return Err(self.latch(ConditionFault::BadSampleTime { dt })),
        };
        let mut out = filtered;
        if let Some(deadband) = &self.config.deadband {
            for (axis, value) in out.iter_mut().enumerate() {
                *value = deadband.apply(axis, *value);
            }
        }
        let wrench = Wrench::from_array(out);
        if !wrench.is_finite() {
            return Err(self.latch(ConditionFault::NonFinite));
        }
        Ok(wrench)
    }

    fn latch(&mut self, fault: ConditionFault) -> ConditionFault {
        self.fault = Some(fault);
        self.tare = None;
        fault
    }

    fn check_sample(
        &mut self,
        record: &RdtRecord,
        raw: &Wrench,
    ) -> core::result::Result<(), ConditionFault> {
        let status = record.status;
        self.stats.last_status = status.0;
        self.stats.monitor_latched = false;
        match status.class() {
            StatusClass::Healthy => {}
            StatusClass::MonitorLatched => self.stats.monitor_latched = true,
            StatusClass::Saturated => return Err(ConditionFault::Saturated { status: status.0 }),
            StatusClass::Error => return Err(ConditionFault::DeviceError { status: status.0 }),
        }
        for ((axis, value), limit) in Axis::ALL.iter().zip(raw.to_array()).zip(self.rated_limit) {
            if value.abs() > limit {
                return Err(ConditionFault::OverRange {
                    axis: *axis,
                    value,
                    limit,
                });
            }
        }
        Ok(())
    }

    fn accumulate_tare(&mut self, raw: &Wrench, gravity: &Wrench) {
        let Some(mut tare) = self.tare else {
            return;
        };
        let sample = match tare.tool {
            TareTool::Attached => *raw - *gravity,
            TareTool::Detached => *raw,
        };
        for (sum, value) in tare.sum.iter_mut().zip(sample.to_array()) {
            *sum += value;
        }
        tare.taken += 1;
        if tare.taken >= tare.target {
            let n = f64::from(tare.taken);
            self.bias = Wrench::from_array(tare.sum.map(|sum| sum / n));
            self.tare = None;
            self.filter_needs_init = true;
            self.stats.tares += 1;
        } else {
            self.tare = Some(tare);
        }
    }

    /// Runs the low-pass filter if configured; `None` if `dt` is invalid for the cutoff.
    fn filter_step(&mut self, x: &[f64; 6], dt: f64) -> Option<[f64; 6]> {
        let Some(cutoff) = self.config.low_pass_cutoff_hz else {
            self.last_filtered = Some(*x);
            return Some(*x);
        };
        let filter = match &mut self.filter {
            Some(filter) => {
                if !filter.set_dt(dt) {
                    return None;
                }
                filter
            }
            None => {
                let filter = self.filter.insert(LowPass6::new(cutoff, dt)?);
                if self.seed_from_last
                    && !self.filter_needs_init
                    && let Some(last) = &self.last_filtered
                {
                    filter.reset_to(last);
                }
                self.seed_from_last = false;
                filter
            }
        };
        if self.filter_needs_init {
            filter.reset_to(x);
            self.filter_needs_init = false;
        }
        let out = filter.step(x);
        self.last_filtered = Some(out);
        Some(out)
    }
}
