//! Wrench conditioning: counts to SI, tare, gravity, lever arm, filter, deadband, faults.

use core::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2};

use dq::types::Vector3;
use nalgebra::Rotation3;
use netft::{
    Axis, Calibration, ConditionFault, ConditionerConfig, Deadband, DeadbandMode, RdtRecord,
    SensorMount, Status, TareTool, ToolLoad, Wrench, WrenchConditioner,
};

const DT: f64 = 0.001;

fn calibration() -> Calibration {
    Calibration::mini45_si_145_5()
}

/// A record carrying `wrench` (sensor frame, N and N·m) with sequence `n`.
fn record(n: u32, wrench: &Wrench) -> RdtRecord {
    RdtRecord {
        rdt_sequence: n,
        ft_sequence: n * 7,
        status: Status(0),
        counts: calibration().wrench_to_counts(wrench),
    }
}

fn assert_close(got: &Wrench, want: &Wrench, tolerance: f64) {
    let error = (got.to_vector6() - want.to_vector6()).norm();
    assert!(
        error <= tolerance,
        "got {got:?}\nwant {want:?}\nerror {error}"
    );
}

fn tool() -> ToolLoad {
    ToolLoad {
        mass: 0.5,
        centre_of_mass: Vector3::new(0.015, -0.01, 0.04),
    }
}

fn orientations() -> [Rotation3<f64>; 6] {
    [
        Rotation3::identity(),
        Rotation3::from_euler_angles(core::f64::consts::PI, 0.0, 0.0),
        Rotation3::from_euler_angles(FRAC_PI_2, 0.0, 0.0),
        Rotation3::from_euler_angles(0.0, -FRAC_PI_2, 0.3),
        Rotation3::from_euler_angles(0.7, -0.4, 2.1),
        Rotation3::from_euler_angles(-2.5, 1.1, -0.9),
    ]
}

#[test]
fn counts_to_si_with_a_known_calibration() {
    let mut conditioner = WrenchConditioner::new(ConditionerConfig::new(calibration())).unwrap();
    let sample = RdtRecord {
        rdt_sequence: 1,
        counts: [1_500_000, -2_000_000, 10_000_000, 250_000, -125_000, 1_000],
        ..RdtRecord::default()
    };
    let out = conditioner
        .step(Some(&sample), &Rotation3::identity(), DT)
        .unwrap();
    assert_close(
        &out,
        &Wrench::from_array([1.5, -2.0, 10.0, 0.25, -0.125, 0.001]),
        1e-12,
    );
}

#[test]
fn no_sample_then_stale_fault_latches_until_cleared() {
    let mut config = ConditionerConfig::new(calibration());
    config.stale_after_cycles = 3;
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let identity = Rotation3::identity();
    assert_eq!(
        conditioner.step(None, &identity, DT),
        Err(ConditionFault::NoSample)
    );
    let first = record(1, &Wrench::from_array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
    assert!(conditioner.step(Some(&first), &identity, DT).is_ok());
    // Held: the same record again and `None` both count as "no new sample".
    assert!(conditioner.step(Some(&first), &identity, DT).is_ok());
    assert!(conditioner.step(None, &identity, DT).is_ok());
    assert_eq!(
        conditioner.step(None, &identity, DT),
        Err(ConditionFault::Stale { cycles: 3 })
    );
    // Latched: a fresh sample does not clear it.
    let second = record(2, &Wrench::zero());
    assert_eq!(
        conditioner.step(Some(&second), &identity, DT),
        Err(ConditionFault::Stale { cycles: 3 })
    );
    conditioner.clear_fault();
    let third = record(3, &Wrench::zero());
    assert!(conditioner.step(Some(&third), &identity, DT).is_ok());
    assert_eq!(conditioner.stats().new_samples, 3);
}

#[test]
fn tare_averages_n_samples_on_request() {
    let mut conditioner = WrenchConditioner::new(ConditionerConfig::new(calibration())).unwrap();
    let identity = Rotation3::identity();
    let offset = Wrench::from_array([2.0, -1.0, 5.0, 0.1, 0.02, -0.03]);
    let mut n = 0;
    let mut step = |conditioner: &mut WrenchConditioner, wrench: Wrench| {
        n += 1;
        conditioner
            .step(Some(&record(n, &wrench)), &identity, DT)
            .unwrap()
    };
    assert_close(&step(&mut conditioner, offset), &offset, 1e-9);
    conditioner.request_tare(4, TareTool::Detached);
    // Noise of ±0.2 N around the offset averages out exactly over the 4 samples.
    let noise = [0.2, -0.2, 0.1, -0.1];
    for (i, e) in noise.iter().enumerate() {
        assert_eq!(conditioner.tare_progress(), Some((i as u32, 4)));
        let noisy = offset + Wrench::from_array([*e; 6]) * 0.01;
        step(&mut conditioner, noisy);
    }
    assert_eq!(conditioner.tare_progress(), None);
    assert_close(&conditioner.bias(), &offset, 1e-9);
    let push = Wrench::from_array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0]);
    assert_close(&step(&mut conditioner, offset + push), &push, 1e-9);
    assert_eq!(conditioner.stats().tares, 1);
}

#[test]
fn untared_gravity_compensation_is_zero_at_any_orientation() {
    let mut config = ConditionerConfig::new(calibration());
    config.tool = tool();
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    for (n, orientation) in orientations().iter().enumerate() {
        let measured = conditioner.tool_gravity(orientation);
        assert!((measured.force.norm() - 0.5 * 9.81).abs() < 1e-9);
        let out = conditioner
            .step(Some(&record(n as u32 + 1, &measured)), orientation, DT)
            .unwrap();
        // Counts quantise to 1e-6 N / N·m.
        assert_close(&out, &Wrench::zero(), 1e-5);
    }
}

#[test]
fn tared_with_tool_subtracts_only_the_change_of_tool_gravity() {
    let mut config = ConditionerConfig::new(calibration());
    config.tool = tool();
    config.mount = SensorMount {
        rotation: Rotation3::from_euler_angles(0.0, 0.0, 0.4),
        translation: Vector3::new(0.0, 0.0, 0.02),
    };
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let offset = Wrench::from_array([3.0, -2.0, 7.5, 0.12, -0.08, 0.05]);
    // The sensor reads offset + tool gravity; tare at a tilted pose.
    let tare_pose = Rotation3::from_euler_angles(0.3, -0.2, 0.1);
    let model = conditioner;
    let reading = |pose: &Rotation3<f64>| offset + model.tool_gravity(pose);
    let at_tare = reading(&tare_pose);
    conditioner.request_tare(10, TareTool::Attached);
    for n in 1..=10 {
        conditioner
            .step(Some(&record(n, &at_tare)), &tare_pose, DT)
            .unwrap();
    }
    // bias = mean(raw) - g(R_tare) = the offset alone.
    assert_close(&conditioner.bias(), &offset, 1e-5);
    for (k, pose) in orientations().iter().enumerate() {
        let out = conditioner
            .step(Some(&record(100 + k as u32, &reading(pose))), pose, DT)
            .unwrap();
        assert_close(&out, &Wrench::zero(), 1e-5);
    }
    // Taring with the tool but treating it as detached would leave a pose-dependent residual.
    let mut wrong = conditioner;
    wrong.request_tare(1, TareTool::Detached);
    wrong
        .step(Some(&record(200, &at_tare)), &tare_pose, DT)
        .unwrap();
    let pose = orientations()[1];
    let residual = wrong
        .step(Some(&record(201, &reading(&pose))), &pose, DT)
        .unwrap();
    assert!(residual.force.norm() > 1.0, "{residual:?}");
}

#[test]
fn device_bias_with_tool_matches_a_software_tare() {
    let mut config = ConditionerConfig::new(calibration());
    config.tool = tool();
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let tare_pose = Rotation3::from_euler_angles(0.5, 0.2, -0.3);
    conditioner.note_device_bias(&tare_pose);
    let g_tare = conditioner.tool_gravity(&tare_pose);
    for (k, pose) in orientations().iter().enumerate() {
        // The box reports w - w(tare) = g(R) - g(R_tare).
        let reported = conditioner.tool_gravity(pose) - g_tare;
        let out = conditioner
            .step(Some(&record(k as u32 + 1, &reported)), pose, DT)
            .unwrap();
        assert_close(&out, &Wrench::zero(), 1e-5);
    }
}

#[test]
fn lever_arm_transform_to_the_flange() {
    let mut config = ConditionerConfig::new(calibration());
    // Sensor 50 mm along the flange's z, its axes turned 90° about z.
    config.mount = SensorMount {
        rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2),
        translation: Vector3::new(0.0, 0.0, 0.05),
    };
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let in_sensor = Wrench::from_array([10.0, 0.0, -4.0, 0.0, 0.2, 0.0]);
    let out = conditioner
        .step(Some(&record(1, &in_sensor)), &Rotation3::identity(), DT)
        .unwrap();
    // f_T = (0, 10, -4); τ_T = R·(0, 0.2, 0) + (0, 0, 0.05) × (0, 10, -4) = (-0.2, 0, 0) + (-0.5, 0, 0).
    assert_close(
        &out,
        &Wrench::from_array([0.0, 10.0, -4.0, -0.7, 0.0, 0.0]),
        1e-9,
    );
}

#[test]
fn filter_step_response_and_cutoff() {
    let mut config = ConditionerConfig::new(calibration());
    config.low_pass_cutoff_hz = Some(20.0);
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let identity = Rotation3::identity();
    // The filter starts at the first value (no start-up transient).
    let zero = conditioner
        .step(Some(&record(1, &Wrench::zero())), &identity, DT)
        .unwrap();
    assert_close(&zero, &Wrench::zero(), 1e-12);
    let step = Wrench::from_array([10.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let mut outputs = Vec::new();
    for n in 2..600 {
        outputs.push(
            conditioner
                .step(Some(&record(n, &step)), &identity, DT)
                .unwrap()
                .force
                .x,
        );
    }
    assert!(outputs[0] < 0.1, "first output {}", outputs[0]);
    let crossing = outputs.iter().position(|&y| y >= 5.0).unwrap();
    // 2nd-order Butterworth at 20 Hz (ωc = 126 rad/s, ζ = 0.707): 50 % after about 12 ms.
    assert!((9..=15).contains(&crossing), "50% at sample {crossing}");
    assert!((outputs.last().unwrap() - 10.0).abs() < 1e-4);

    // -3 dB at the cutoff: drive a 20 Hz sine through the whole pipeline.
    let mut config = ConditionerConfig::new(calibration());
    config.low_pass_cutoff_hz = Some(20.0);
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let mut peak = 0.0f64;
    for n in 0..4000u32 {
        let t = f64::from(n) * DT;
        let x = 100.0 * (2.0 * core::f64::consts::PI * 20.0 * t).sin();
        let out = conditioner
            .step(
                Some(&record(
                    n + 1,
                    &Wrench::from_array([x, 0.0, 0.0, 0.0, 0.0, 0.0]),
                )),
                &identity,
                DT,
            )
            .unwrap();
        if n > 2000 {
            peak = peak.max(out.force.x.abs());
        }
    }
    assert!(
        (peak / 100.0 - FRAC_1_SQRT_2).abs() < 0.005,
        "gain {}",
        peak / 100.0
    );
}

#[test]
fn deadband_modes() {
    for (mode, expected_fx) in [(DeadbandMode::Shrink, 0.5), (DeadbandMode::Zero, 1.0)] {
        let mut config = ConditionerConfig::new(calibration());
        config.deadband = Some(Deadband::uniform(0.5, 0.01, mode));
        let mut conditioner = WrenchConditioner::new(config).unwrap();
        let input = Wrench::from_array([1.0, 0.4, -0.6, 0.005, -0.02, 0.0]);
        let out = conditioner
            .step(Some(&record(1, &input)), &Rotation3::identity(), DT)
            .unwrap();
        let shrink = mode == DeadbandMode::Shrink;
        let expected = [
            expected_fx,
            0.0,
            if shrink { -0.1 } else { -0.6 },
            0.0,
            if shrink { -0.01 } else { -0.02 },
            0.0,
        ];
        assert_close(&out, &Wrench::from_array(expected), 1e-9);
    }
}

#[test]
fn saturation_status_bit_is_a_latched_fault() {
    let mut conditioner = WrenchConditioner::new(ConditionerConfig::new(calibration())).unwrap();
    let identity = Rotation3::identity();
    let mut saturated = record(1, &Wrench::zero());
    saturated.status = Status::SATURATED_WORD;
    let fault = ConditionFault::Saturated {
        status: 0x8002_0000,
    };
    assert_eq!(
        conditioner.step(Some(&saturated), &identity, DT),
        Err(fault)
    );
    conditioner.clear_fault();
    // The rejected sample is not held: nothing to output until a good one arrives.
    assert_eq!(
        conditioner.step(None, &identity, DT),
        Err(ConditionFault::NoSample)
    );
    let mut again = record(2, &Wrench::zero());
    again.status = Status::SATURATED_WORD;
    assert_eq!(conditioner.step(Some(&again), &identity, DT), Err(fault));
    // Latched: a good sample does not clear it.
    assert_eq!(
        conditioner.step(Some(&record(6, &Wrench::zero())), &identity, DT),
        Err(fault)
    );
    conditioner.clear_fault();
    assert!(
        conditioner
            .step(Some(&record(3, &Wrench::zero())), &identity, DT)
            .is_ok()
    );
    // A monitor latch alone is a warning, other bits a device error.
    let mut latched = record(4, &Wrench::zero());
    latched.status = Status(0x8001_0000);
    assert!(conditioner.step(Some(&latched), &identity, DT).is_ok());
    assert!(conditioner.stats().monitor_latched);
    let mut broken = record(5, &Wrench::zero());
    broken.status = Status(0x8000_0100);
    assert_eq!(
        conditioner.step(Some(&broken), &identity, DT),
        Err(ConditionFault::DeviceError {
            status: 0x8000_0100
        })
    );
}

#[test]
fn any_axis_beyond_the_rated_range_is_a_fault() {
    let mut config = ConditionerConfig::new(calibration());
    config.over_range_ratio = 1.0;
    let identity = Rotation3::identity();
    let rated = calibration().rated_range_si();
    for axis in 0..6 {
        let mut conditioner = WrenchConditioner::new(config).unwrap();
        let mut values = [0.0; 6];
        values[axis] = rated[axis] * 0.999;
        assert!(
            conditioner
                .step(Some(&record(1, &Wrench::from_array(values))), &identity, DT)
                .is_ok()
        );
        values[axis] = -rated[axis] * 1.001;
        match conditioner.step(Some(&record(2, &Wrench::from_array(values))), &identity, DT) {
            Err(ConditionFault::OverRange {
                axis: got, limit, ..
            }) => {
                assert_eq!(got, Axis::ALL[axis]);
                assert_eq!(limit, rated[axis]);
            }
            other => panic!("axis {axis}: {other:?}"),
        }
    }
}

#[test]
fn bad_inputs_are_faults_not_panics() {
    let mut config = ConditionerConfig::new(calibration());
    config.low_pass_cutoff_hz = Some(300.0);
    let identity = Rotation3::identity();
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY, 0.002] {
        let mut conditioner = WrenchConditioner::new(config).unwrap();
        assert!(
            matches!(
                conditioner.step(Some(&record(1, &Wrench::zero())), &identity, dt),
                Err(ConditionFault::BadSampleTime { .. })
            ),
            "dt {dt}"
        );
    }
    let mut with_tool = ConditionerConfig::new(calibration());
    with_tool.tool = tool();
    let mut conditioner = WrenchConditioner::new(with_tool).unwrap();
    let nan = Rotation3::from_matrix_unchecked(dq::types::Matrix3::from_element(f64::NAN));
    assert_eq!(
        conditioner.step(Some(&record(1, &Wrench::zero())), &nan, DT),
        Err(ConditionFault::NonFinite)
    );
}

#[test]
fn invalid_configuration_names_the_field() {
    let base = ConditionerConfig::new(calibration());
    let mut bad = base;
    bad.tool.mass = -1.0;
    assert!(matches!(
        WrenchConditioner::new(bad),
        Err(netft::Error::InvalidConfig {
            field: "tool.mass",
            ..
        })
    ));
    let mut bad = base;
    bad.stale_after_cycles = 0;
    assert!(matches!(
        WrenchConditioner::new(bad),
        Err(netft::Error::InvalidConfig {
            field: "stale_after_cycles",
            ..
        })
    ));
    let mut bad = base;
    bad.low_pass_cutoff_hz = Some(f64::NAN);
    assert!(matches!(
        WrenchConditioner::new(bad),
        Err(netft::Error::InvalidConfig {
            field: "low_pass_cutoff_hz",
            ..
        })
    ));
    let mut bad = base;
    bad.mount.rotation = Rotation3::from_matrix_unchecked(dq::types::Matrix3::from_element(2.0));
    assert!(matches!(
        WrenchConditioner::new(bad),
        Err(netft::Error::InvalidConfig {
            field: "mount.rotation",
            ..
        })
    ));
}

#[test]
fn live_filter_change_does_not_step_the_output() {
    let mut config = ConditionerConfig::new(calibration());
    config.low_pass_cutoff_hz = Some(5.0);
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let identity = Rotation3::identity();
    let zero = Wrench::zero();
    conditioner
        .step(Some(&record(1, &zero)), &identity, DT)
        .unwrap();
    // Halfway up a step through the slow filter, switch to a fast one.
    let step = Wrench::from_array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut last = 0.0;
    for n in 2..40 {
        last = conditioner
            .step(Some(&record(n, &step)), &identity, DT)
            .unwrap()
            .force
            .x;
    }
    assert!(last > 1.0 && last < 9.0, "mid-step value {last}");
    conditioner
        .set_filtering(
            Some(50.0),
            Some(Deadband::uniform(0.2, 0.01, DeadbandMode::Shrink)),
        )
        .unwrap();
    let next = conditioner
        .step(Some(&record(40, &step)), &identity, DT)
        .unwrap()
        .force
        .x;
    // Seeded at the last filtered value: one cycle of a 50 Hz filter, minus the deadband.
    assert!(
        next >= last - 0.2 - 1e-9,
        "output fell from {last} to {next}"
    );
    assert!(next - last < 1.0, "output jumped from {last} to {next}");
    let mut settled = 0.0;
    for n in 41..200 {
        settled = conditioner
            .step(Some(&record(n, &step)), &identity, DT)
            .unwrap()
            .force
            .x;
    }
    assert!(
        (settled - 9.8).abs() < 1e-3,
        "settles at 10 N minus the deadband, got {settled}"
    );
    // A bad value is refused and nothing changes.
    let refused = conditioner.set_filtering(Some(f64::NAN), None);
    assert!(refused.is_err());
    let again = conditioner
        .step(Some(&record(200, &step)), &identity, DT)
        .unwrap()
        .force
        .x;
    assert!(
        (again - 9.8).abs() < 1e-3,
        "deadband kept after a refused change: {again}"
    );
}
