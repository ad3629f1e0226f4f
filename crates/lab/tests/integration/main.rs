//! `dq-lab`'s integration tests, in one test binary (one link of the library and its
//! plotting stack instead of six). Run one group with its module path, e.g.
//! `cargo test -p dq-lab --test integration experiment_cli::`.

mod cli_kinematics;
mod cli_margin;
mod cli_ranges;
mod demo_live;
mod demo_stop;
mod experiment_cli;
mod experiment_equivalence;
mod experiment_stack;
mod experiment_wilcoxon;
mod latency_bench_cli;
mod path_cli;
mod progress_cli;
mod replay_exports;
