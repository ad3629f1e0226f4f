//! One controller cycle (outer + FK/J/J̇ + inner) allocates nothing.

mod common;

use common::*;
use control::{ControlInput, Controller, Gains, Wrench};
use dq::{Vector3, Vector7};
use kinematics::Lwr4;

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn ten_thousand_cycles_allocate_nothing() {
    let gains = Gains::paper();
    let robot = Lwr4::with_flange();
    let x_d = robot.fk(&Vector7::from(Q0)) * pose([0.2, 0.4, 1.0], 0.6, [0.04, -0.03, 0.02]);
    let mut c = Controller::new(robot, Q0, Some(x_d)).expect("valid");
    let before = alloc_count::allocations_on_this_thread();
    let mut acc = 0.0;
    for k in 0..10_000 {
        let t = k as f64 * DT;
        let w = Wrench::new(
            Vector3::new((0.5 * t).sin() * 4.0, 1.0, -2.0),
            Vector3::new(0.0, 0.1, 0.0),
        );
        let out = c.step(
            &ControlInput {
                q_measured: c.q_cmd(),
                wrench_base: w,
                dt: DT,
            },
            &gains,
        );
        acc += out.energy.total;
    }
    let after = alloc_count::allocations_on_this_thread();
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "{} allocations in 10 000 cycles",
        after - before
    );
}

#[test]
fn ten_thousand_cycles_with_a_moving_desired_pose_allocate_nothing() {
    let gains = Gains::paper();
    let robot = Lwr4::with_flange();
    let x0 = robot.fk(&Vector7::from(Q0));
    let x1 = x0 * pose([0.2, 0.4, 1.0], 0.3, [0.04, -0.03, 0.02]);
    let path = motion::Segment::from_limits(&x0, &x1, &motion::Limits::default()).expect("valid");
    let mut c = Controller::new(robot, Q0, None).expect("valid");
    let before = alloc_count::allocations_on_this_thread();
    let mut acc = 0.0;
    for k in 1..=10_000 {
        let d = path.evaluate(k as f64 * DT);
        let desired = control::DesiredMotion {
            x: d.x,
            x_dot: d.x_dot,
            x_ddot: d.x_ddot,
        };
        let input = ControlInput {
            q_measured: c.q_cmd(),
            wrench_base: Wrench::new(Vector3::new(1.0, -2.0, 0.5), Vector3::zeros()),
            dt: DT,
        };
        acc += c.step_moving(&input, &desired, &gains).energy.total;
    }
    let after = alloc_count::allocations_on_this_thread();
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "{} allocations", after - before);
}

#[test]
fn counter_sees_allocations() {
    // Guards against a counter that can never fire (allocator not installed).
    let n = alloc_count::allocations_during(|| {
        std::hint::black_box(vec![0u8; 16]);
    });
    assert!(n > 0, "the counting allocator is not installed");
}
