//! Whether `systemd-analyze` runs on this machine: the unit-file test is ignored (with its
//! reason) where it does not, instead of passing without checking anything.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(has_systemd_analyze)");
    println!("cargo::rerun-if-env-changed=PATH");
    let runs = std::process::Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if runs {
        println!("cargo::rustc-cfg=has_systemd_analyze");
    }
}
