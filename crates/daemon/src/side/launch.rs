//! Starting a daemon: command-line overrides, the sockets, the RT thread (real-time setup,
//! then waiting for its settings), then the side thread, which reads the sensor calibration
//! when the box answers and lets the loop start. Used by `run` and by `demo`.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context as _;

pub use super::calibration_fetch::{
    CALIBRATION_DEADLINE, MAX_CALIBRATION_BYTES, fetch_calibration,
};
use super::{SideHandle, SideOutcome, SideSettings};
use crate::config::{Calibration, Config};
use crate::rt::{self, KrlChoice, MonitorSnapshot, RtCommand, RtSockets};

/// Command-line overrides of the file (`--fri-bind`, `--netft`, `--log-dir`), applied again
/// to every reloaded file so they never look like restart-key changes.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `network.fri_bind`.
    pub fri_bind: Option<SocketAddr>,
    /// `network.robot_address` (and its port when given, `IP:PORT`).
    pub robot: Option<(std::net::IpAddr, Option<u16>)>,
    /// `robot.krl`.
    pub krl: Option<KrlChoice>,
    /// `network.sensor_address`.
    pub netft: Option<SocketAddr>,
    /// `network.sensor_http`.
    pub netft_http: Option<SocketAddr>,
    /// `logging.dir`.
    pub log_dir: Option<PathBuf>,
    /// `control_socket.path`.
    pub control_socket: Option<PathBuf>,
}

impl Overrides {
    /// `config` with the overrides applied.
    pub fn apply(&self, mut config: Config) -> Config {
        if let Some(a) = self.fri_bind {
            config.network.fri_bind = a;
        }
        if let Some((ip, port)) = self.robot {
            config.network.robot_address = ip;
            config.network.robot_port = port;
        }
        if let Some(k) = self.krl {
            config.robot.krl = k;
        }
        if let Some(a) = self.netft {
            config.network.sensor_address = a;
        }
        if let Some(a) = self.netft_http {
            config.network.sensor_http = a;
        }
        if let Some(d) = &self.log_dir {
            config.logging.dir = d.clone();
        }
        if let Some(p) = &self.control_socket {
            config.control_socket.path = p.clone();
        }
        config
    }

    /// `text` (a configuration file) with the overrides written in, and `fri_bound` (the FRI
    /// socket's bound address: the port the OS picked for a port 0) as `network.fri_bind`; the
    /// rest (comments, layout) as it was. The configuration in force, as the session log
    /// records it, and one that validates (a port 0 would not).
    ///
    /// # Errors
    /// `text` is not TOML, or an overridden path is not UTF-8 (TOML cannot hold it).
    pub fn logged_text(&self, text: &str, fri_bound: Option<SocketAddr>) -> anyhow::Result<String> {
        let mut doc: toml_edit::DocumentMut = text
            .parse()
            .context("the configuration text for the log is not TOML")?;
        let path = |p: &PathBuf, flag: &str| {
            p.to_str()
                .map(str::to_owned)
                .with_context(|| format!("{flag} {} is not UTF-8", p.display()))
        };
        let mut values = Vec::new();
        if let Some(a) = fri_bound.or(self.fri_bind) {
            values.push(("network", "fri_bind", a.to_string()));
        }
        if let Some((ip, port)) = self.robot {
            let text = match port {
                Some(port) => SocketAddr::new(ip, port).to_string(),
                None => ip.to_string(),
            };
            values.push(("network", "robot_address", text));
        }
        if let Some(k) = self.krl {
            values.push(("robot", "krl", k.name().to_owned()));
        }
        if let Some(a) = self.netft {
            values.push(("network", "sensor_address", a.to_string()));
        }
        if let Some(a) = self.netft_http {
            values.push(("network", "sensor_http", a.to_string()));
        }
        if let Some(d) = &self.log_dir {
            values.push(("logging", "dir", path(d, "--log-dir")?));
        }
        if let Some(p) = &self.control_socket {
            values.push(("control_socket", "path", path(p, "--control-socket")?));
        }
        for (table, key, value) in values {
            // Unchanged values keep their line as written (a trailing comment included).
            let current = doc
                .get(table)
                .and_then(|t| t.get(key))
                .and_then(|v| v.as_str());
            if current != Some(value.as_str()) {
                let entry = doc.entry(table).or_insert_with(toml_edit::table);
                let Some(t) = entry.as_table_like_mut() else {
                    anyhow::bail!("`{table}` in the configuration text is not a table");
                };
                // In place when present: the comment lines above a key belong to the key.
                match t.get_mut(key) {
                    Some(item) => *item = toml_edit::value(value),
                    None => {
                        t.insert(key, toml_edit::value(value));
                    }
                }
            }
        }
        Ok(doc.to_string())
    }
}

/// What to start.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// File SIGHUP re-reads.
    pub config_path: Option<PathBuf>,
    /// Validated configuration, overrides applied.
    pub config: Config,
    /// The file's text (the overrides are written into it for the log).
    pub config_text: String,
    /// The overrides.
    pub overrides: Overrides,
}

/// A running daemon.
#[derive(Debug)]
pub struct Daemon {
    /// The side thread.
    pub side: SideHandle,
    /// Bound FRI address.
    pub fri_addr: Option<SocketAddr>,
    /// The address the live view listens on, if it serves.
    pub live_addr: Option<SocketAddr>,
}

impl Daemon {
    /// Asks for an orderly stop (as SIGTERM does).
    pub fn shutdown(&self) {
        let _ = self.side.commands.send(RtCommand::Shutdown);
    }

    /// RT counters now.
    pub fn snapshot(&self) -> MonitorSnapshot {
        self.side.monitor.snapshot()
    }

    /// Whether the side thread (and so the daemon) has ended.
    pub fn is_finished(&self) -> bool {
        self.side.thread.is_finished()
    }

    /// Waits until the daemon has stopped and the log is finished.
    pub fn wait(self) -> SideOutcome {
        self.side.thread.join().unwrap_or(SideOutcome {
            log_files: Vec::new(),
            log_error: Some("the side thread panicked".into()),
        })
    }
}

/// What the daemon assumes when the box's `netftapi2.xml` lacks `cfgmr` or `comrdtrate`
/// (reduced documents, e.g. pyNetFT's fake sensor): the Mini45 SI-145-5's rated ranges (the
/// ones an explicit calibration uses too) and `sensor.rdt_rate_hz`.
pub fn xml_fallback(config: &Config) -> netft::XmlFallback {
    netft::XmlFallback {
        rated_range_si: netft::Calibration::mini45_si_145_5().rated_range,
        rdt_rate: config.sensor.rdt_rate_hz,
    }
}

/// Starts the RT and side threads.
///
/// # Errors
/// Calibration, sockets, real-time setup (when required) or the control socket.
pub fn launch(options: LaunchOptions) -> anyhow::Result<Daemon> {
    let config = &options.config;
    // First, so that a bad path refuses the start before the sensor or the robot is touched.
    let socket_path = config.control_socket.path.clone();
    let listener = super::control_socket::bind(&socket_path)?;
    let started = start_threads(options, listener);
    if started.is_err() {
        // Ours (just bound): leave no stale socket behind a refused start.
        let _ = std::fs::remove_file(&socket_path);
    }
    started
}

fn start_threads(
    options: LaunchOptions,
    listener: std::os::unix::net::UnixListener,
) -> anyhow::Result<Daemon> {
    let config = &options.config;
    // From the file now, or from the box once it answers (the side thread waits for it).
    let calibration = match config.sensor.calibration {
        Calibration::Auto => None,
        Calibration::Explicit {
            counts_per_force,
            counts_per_torque,
        } => {
            let mini45 = netft::Calibration::mini45_si_145_5();
            let explicit = netft::Calibration::new(
                counts_per_force,
                counts_per_torque,
                mini45.force_unit,
                mini45.torque_unit,
                mini45.rated_range,
            )
            .context("sensor.counts_per_force / counts_per_torque")?;
            Some(explicit)
        }
    };
    let sockets = RtSockets::bind(config)?;
    let fri_addr = sockets.fri_addr();
    let config_text = options
        .overrides
        .logged_text(&options.config_text, fri_addr)?;
    let handles = rt::start(&config.realtime, sockets)?;
    let side = super::start(
        SideSettings {
            config_path: options.config_path,
            config: options.config,
            config_text,
            overrides: options.overrides,
            calibration,
            fri_bind: fri_addr,
        },
        handles,
        listener,
    )?;
    let live_addr = side.live_addr;
    Ok(Daemon {
        side,
        fri_addr,
        live_addr,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SHIPPED_CONFIG;

    /// Every command-line override of `run` and `demo`, as the log must record it.
    fn all_overrides() -> Overrides {
        Overrides {
            fri_bind: Some("127.0.0.1:0".parse().unwrap()),
            robot: Some(("::1".parse().unwrap(), Some(49939))),
            krl: Some(KrlChoice::Stanford),
            netft: Some("127.0.0.2:49152".parse().unwrap()),
            netft_http: Some("[::1]:8080".parse().unwrap()),
            log_dir: Some(PathBuf::from("/tmp/logs \"here\"")),
            control_socket: Some(PathBuf::from("/tmp/dq.sock")),
        }
    }

    #[test]
    fn the_logged_text_is_the_configuration_in_force() {
        let overrides = all_overrides();
        let bound: SocketAddr = "127.0.0.1:40123".parse().unwrap();
        let text = overrides.logged_text(SHIPPED_CONFIG, Some(bound)).unwrap();
        let logged = Config::from_toml_str(&text, "logged").unwrap();
        let mut in_force = overrides.apply(Config::from_toml_str(SHIPPED_CONFIG, "file").unwrap());
        in_force.network.fri_bind = bound;
        in_force.source = logged.source.clone();
        assert_eq!(logged, in_force);
        assert_ne!(
            logged,
            Config::from_toml_str(SHIPPED_CONFIG, "file").unwrap()
        );
        // Only the overridden values changed: comments and every other line stay.
        let changed: Vec<(&str, &str)> = SHIPPED_CONFIG
            .lines()
            .zip(text.lines())
            .filter(|(a, b)| a != b)
            .collect();
        assert_eq!(changed.len(), 7, "{changed:#?}");
        assert_eq!(SHIPPED_CONFIG.lines().count(), text.lines().count());
    }

    #[test]
    fn no_overrides_leave_the_text_as_it_is() {
        let text = Overrides::default()
            .logged_text(SHIPPED_CONFIG, Some("0.0.0.0:49938".parse().unwrap()))
            .unwrap();
        assert_eq!(text, SHIPPED_CONFIG);
    }

    #[test]
    fn an_override_of_a_key_the_file_lacks_is_added() {
        let overrides = Overrides {
            log_dir: Some(PathBuf::from("/srv/logs")),
            ..Overrides::default()
        };
        let text = overrides
            .logged_text("[robot]\nsample_time_s = 0.005\n", None)
            .unwrap();
        let value: toml::Table = text.parse().unwrap();
        assert_eq!(value["logging"]["dir"].as_str(), Some("/srv/logs"));
        assert_eq!(value["robot"]["sample_time_s"].as_float(), Some(0.005));
    }
}
