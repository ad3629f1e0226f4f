//! The daemon's integration tests, in one test binary (each test binary links the whole
//! library: one link instead of twelve). `daemon_alloc` is a binary of its own: it installs a
//! counting global allocator. Run one group with its module path, e.g.
//! `cargo test -p dq-admittance --test integration daemon_faults::`.

#[path = "../daemon_common/mod.rs"]
mod daemon_common;

mod config_check_cli;
mod config_docs;
mod config_ranges;
mod config_validation;
mod daemon_answer;
mod daemon_clock_step;
mod daemon_faults;
mod daemon_journal;
mod daemon_liveness;
mod daemon_log;
mod daemon_log_loss;
mod daemon_loopback;
mod daemon_motion;
mod daemon_side_faults;
mod daemon_stream;
mod daemon_systemd;
mod daemon_untrusted;
mod daemon_untrusted_krc;
mod daemon_waiting;
mod live_view;
mod reload_ranges;
mod replay_cli;
mod replay_corrupt;
