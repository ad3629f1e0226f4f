//! How long one full controller step takes when the CPU did something else (or nothing)
//! just before it, against the warm criterion figure (`cargo bench -p control`).
//!
//! `cargo run --release -p control --example cold_step` (pin it: `taskset -c 0 ...`). For
//! each case, 2000 steps are timed one by one after the case's preparation: nothing
//! (warm), writing 1 MiB (evicts L1 and L2), writing 64 MiB (evicts L3), sleeping 1 ms
//! (the CPU idles as between two real-time cycles), and sleeping 0.9 ms, running a step on
//! a copy (the daemon's rehearsal), then sleeping 0.1 ms. Prints p50 / p99 / max in ns.
//! Used in docs/performance.md, "Idle polling".

use std::hint::black_box;
use std::time::{Duration, Instant};

use control::{ControlInput, Gains, Wrench};
use dq::Vector3;

#[path = "../benches/support/displaced.rs"]
mod displaced;

const STEPS: usize = 2000;

fn main() {
    let mut controller = displaced::displaced_controller();
    let gains = Gains::paper();
    let input = ControlInput {
        q_measured: displaced::Q,
        wrench_base: Wrench::new(Vector3::new(3.0, -2.0, 1.0), Vector3::new(0.1, 0.2, -0.1)),
        dt: 0.005,
    };
    let mut junk = vec![0u8; 64 << 20];
    let cases = [
        "warm",
        "after writing 1 MiB",
        "after writing 64 MiB",
        "after sleeping 1 ms",
        "after a rehearsal",
    ];
    for (case, name) in cases.iter().enumerate() {
        let mut ns = Vec::with_capacity(STEPS);
        for i in 0..STEPS {
            let byte = i as u8;
            match case {
                1 => touch(&mut junk[..1 << 20], byte),
                2 => touch(&mut junk, byte),
                3 => std::thread::sleep(Duration::from_millis(1)),
                4 => {
                    std::thread::sleep(Duration::from_micros(900));
                    let mut copy = controller;
                    black_box(copy.step(&input, &gains));
                    std::thread::sleep(Duration::from_micros(100));
                }
                _ => {}
            }
            let step_input = ControlInput {
                q_measured: controller.q_cmd(),
                ..input
            };
            let t0 = Instant::now();
            black_box(controller.step(black_box(&step_input), &gains));
            ns.push(t0.elapsed().as_nanos() as u64);
        }
        ns.sort_unstable();
        println!(
            "{name:22} p50 {:6} ns  p99 {:6} ns  max {:7} ns",
            ns[STEPS / 2],
            ns[STEPS * 99 / 100],
            ns[STEPS - 1]
        );
    }
}

/// Writes one byte per cache line of `buf`.
fn touch(buf: &mut [u8], byte: u8) {
    for b in buf.iter_mut().step_by(64) {
        *b = b.wrapping_add(byte);
    }
}
