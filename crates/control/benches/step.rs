//! One full controller cycle (outer + FK/J/J̇ + inner) and its parts.

use std::hint::black_box;

use control::{
    Admittance, ControlInput, Controller, DampedInverse, DesiredMotion, Gains, InnerState,
    Kinematics, Reference, Wrench, inner_step,
};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use dq::{DualQuaternion, Vector3, Vector6, Vector7, q8, q8_dot};

#[path = "support/displaced.rs"]
mod displaced;

fn displaced_controller() -> (Controller, [f64; 7]) {
    (displaced::displaced_controller(), displaced::Q)
}

fn bench(c: &mut Criterion) {
    let gains = Gains::paper();
    let (mut ctl, q) = displaced_controller();
    let input = ControlInput {
        q_measured: q,
        wrench_base: Wrench::new(Vector3::new(3.0, -2.0, 1.0), Vector3::new(0.1, 0.2, -0.1)),
        dt: 0.005,
    };
    // Warm up into a moving state so q̇ ≠ 0.
    for _ in 0..50 {
        let out = ctl.step(
            &ControlInput {
                q_measured: ctl.q_cmd(),
                ..input
            },
            &gains,
        );
        black_box(out);
    }
    let moving = ctl;
    let q_now = moving.q_cmd();
    c.bench_function("full_step", |b| {
        b.iter(|| {
            let mut k = moving;
            black_box(k.step(
                black_box(&ControlInput {
                    q_measured: q_now,
                    ..input
                }),
                &gains,
            ))
        })
    });

    // The same cycle with a desired pose that moves (a move through x_d, evaluated mid-way).
    let x_d_now = moving.x_d();
    let path = motion::Segment::from_limits(
        &x_d_now,
        &(x_d_now * DualQuaternion::from_translation(&Vector3::new(0.05, 0.0, 0.0))),
        &motion::Limits::default(),
    )
    .expect("valid move");
    let d = path.evaluate(0.4 * path.duration());
    let desired = DesiredMotion {
        x: d.x,
        x_dot: d.x_dot,
        x_ddot: d.x_ddot,
    };
    c.bench_function("full_step_moving", |b| {
        b.iter(|| {
            let mut k = moving;
            black_box(k.step_moving(
                black_box(&ControlInput {
                    q_measured: q_now,
                    ..input
                }),
                black_box(&desired),
                &gains,
            ))
        })
    });

    // What a command cycle of the daemon runs during a move: the generator's step (the
    // trajectory evaluated at the cycle's time) and the moving step.
    let mut generator = motion::Generator::at_rest(
        &x_d_now,
        &motion::GeneratorSettings {
            limits: motion::Limits::default(),
            natural_frequency: motion::DEFAULT_NATURAL_FREQUENCY,
            stream_timeout_s: 0.2,
        },
    )
    .expect("valid");
    generator
        .start_plan(
            &[motion::Waypoint {
                time: f64::NAN,
                pose: path.end(),
            }],
            motion::Source::Move,
            1,
            false,
        )
        .expect("within the limits");
    for _ in 0..100 {
        black_box(generator.step(0.005).ok());
    }
    let planned = generator;
    c.bench_function("generator_and_full_step_moving", |b| {
        // The copies each iteration starts from are made outside the timing (the generator is
        // several kB; the RT thread steps it in place).
        b.iter_batched_ref(
            || (planned, moving),
            |(g, k)| {
                let desired = g
                    .step(black_box(0.005))
                    .map(|(d, _)| DesiredMotion {
                        x: d.x,
                        x_dot: d.x_dot,
                        x_ddot: d.x_ddot,
                    })
                    .unwrap_or(DesiredMotion::at_rest(x_d_now));
                black_box(k.step_moving(
                    black_box(&ControlInput {
                        q_measured: q_now,
                        ..input
                    }),
                    &desired,
                    &gains,
                ))
            },
            BatchSize::SmallInput,
        )
    });

    let outer = *moving.admittance();
    let x_d = moving.x_d();
    c.bench_function("outer_step", |b| {
        b.iter(|| {
            let mut o: Admittance = outer;
            black_box(
                o.step(black_box(&x_d), &input.wrench_base, &gains, 0.005)
                    .ok(),
            )
        })
    });

    let robot = *moving.robot();
    let qv = Vector7::from(q_now);
    let qd = Vector7::from(moving.qdot_cmd());
    c.bench_function("fk_jacobians", |b| {
        b.iter(|| black_box(robot.fk_jacobians(black_box(&qv), black_box(&qd))))
    });

    let (x, j, j_dot) = robot.fk_jacobians(&qv, &qd);
    let mut o = outer;
    let step = o
        .step(&x_d, &input.wrench_base, &gains, 0.005)
        .expect("finite");
    let reference = Reference {
        x: step.x_r,
        x_dot: step.x_r_dot,
        x_ddot: step.x_r_ddot,
    };
    let kin = Kinematics { x, j, j_dot };
    let state = InnerState {
        q_cmd: qv,
        q_dot: qd,
        singular_direction: Vector6::repeat(1.0 / 6f64.sqrt()),
    };
    c.bench_function("inner_step", |b| {
        b.iter(|| black_box(inner_step(black_box(&state), &kin, &reference, &gains, 0.005).ok()))
    });

    let a = (x.conj() * step.x_r).short_way();
    let ydot = Vector6::new(0.01, -0.02, 0.03, 0.001, 0.002, -0.001);
    c.bench_function("q8_and_q8_dot", |b| {
        b.iter(|| black_box((q8(black_box(&a)), q8_dot(black_box(&a), &ydot))))
    });

    let n6 = control::q8_pinv(&a).expect("Q8 full rank") * (step.x_r.haminus8() * dq::c8() * j);
    let spec = gains.spec().singularity;
    c.bench_function("damped_inverse_6x7", |b| {
        b.iter(|| {
            let mut d = Vector6::repeat(1.0 / 6f64.sqrt());
            black_box(DampedInverse::new(black_box(&n6), &spec, &mut d).map(|inv| inv.solve(&ydot)))
        })
    });
}

/// The supervisor's checks before the controller runs, with and without the measured
/// joints' plausibility against the previous measurement and the last command.
fn supervisor(c: &mut Criterion) {
    use control::safety::{MeasuredMotion, PreCheck, SafetyConfig, SensorHealth, Supervisor};
    let config = SafetyConfig {
        position_lower: [-2.9; 7],
        position_upper: [2.9; 7],
        position_margin: 0.05,
        joint_velocity: [0.2; 7],
        joint_acceleration: [2.0; 7],
        max_translation: 0.3,
        max_rotation: 1.0,
        max_force: 80.0,
        max_torque: 8.0,
        hold_deceleration: 1.0,
    };
    let q = displaced::Q;
    let pre = PreCheck {
        q_measured: q,
        wrench: Wrench::new(Vector3::new(3.0, -2.0, 1.0), Vector3::new(0.1, 0.2, -0.1)),
        sensor: SensorHealth::Ok,
        quality_ok: true,
        fallback: false,
        motion: None,
    };
    let moved = PreCheck {
        motion: Some(MeasuredMotion {
            q_previous: q.map(|v| v - 0.0009),
            q_commanded: Some(q.map(|v| v + 0.0009)),
            elapsed_s: 0.005,
        }),
        ..pre
    };
    let mut s = Supervisor::new(config).expect("valid bounds");
    c.bench_function("check_inputs_without_motion", |b| {
        b.iter(|| black_box(s.check_inputs(black_box(7), black_box(&pre))))
    });
    c.bench_function("check_inputs_with_measured_motion", |b| {
        b.iter(|| black_box(s.check_inputs(black_box(7), black_box(&moved))))
    });
}

criterion_group!(benches, bench, supervisor);
criterion_main!(benches);
