//! The control socket's client side (`dq-admittance status`, `tare`, `clear-fault`, and the
//! tests): one request, one reply, and connection errors in the operator's terms.

use std::path::Path;

use anyhow::Context as _;
use serde_json::{Value, json};

/// Client side: sends one request, returns the reply (blocking; for the CLI and tests).
///
/// # Errors
/// Connecting (with the reason in the operator's terms: not in the socket's group, no daemon
/// listening), writing or reading failed, or the reply is not JSON.
pub fn request(path: &Path, cmd: &str) -> anyhow::Result<Value> {
    request_value(path, &json!({"cmd": cmd}))
}

/// As [`request`], with the whole request object (`{"cmd": "move", "motion": {...}}`).
///
/// # Errors
/// As [`request`].
pub fn request_value(path: &Path, request: &Value) -> anyhow::Result<Value> {
    use std::io::{BufRead as _, Write as _};
    let mut stream =
        std::os::unix::net::UnixStream::connect(path).map_err(|e| connect_error(path, &e))?;
    // A plan's dry run takes up to a few seconds.
    stream.set_read_timeout(Some(std::time::Duration::from_secs(15)))?;
    writeln!(stream, "{request}")?;
    let mut line = String::new();
    std::io::BufReader::new(stream).read_line(&mut line)?;
    serde_json::from_str(&line).with_context(|| format!("bad reply {line:?}"))
}

/// Why `connect` failed, as the operator can act on it.
fn connect_error(path: &Path, e: &std::io::Error) -> anyhow::Error {
    use std::io::ErrorKind;
    match e.kind() {
        ErrorKind::PermissionDenied => {
            let (group, of) = socket_group(path);
            anyhow::anyhow!(
                "permission denied: you are not in group {group} (the group of {}); ask for it, or use sudo",
                of.display()
            )
        }
        ErrorKind::NotFound | ErrorKind::ConnectionRefused => {
            anyhow::anyhow!("no daemon is listening on {}", path.display())
        }
        _ => anyhow::anyhow!("connecting to {}: {e}", path.display()),
    }
}

/// The group (its name from /etc/group, or its number) of the socket, or of the nearest
/// directory above it this user can look at, and which path that is: a user outside the
/// group cannot even look at the socket inside the service's runtime directory (0750), and
/// that directory's group is the one to ask for.
fn socket_group(path: &Path) -> (String, &Path) {
    use std::os::unix::fs::MetadataExt as _;
    let Some((of, meta)) = path
        .ancestors()
        .find_map(|p| std::fs::metadata(p).ok().map(|m| (p, m)))
    else {
        return ("?".into(), path);
    };
    let gid = meta.gid();
    let name = std::fs::read_to_string("/etc/group")
        .ok()
        .and_then(|groups| group_name(&groups, gid))
        .unwrap_or_else(|| gid.to_string());
    (name, of)
}

/// The name of `gid` in /etc/group's text (`name:password:gid:members`).
pub fn group_name(groups: &str, gid: u32) -> Option<String> {
    groups.lines().find_map(|line| {
        let mut fields = line.split(':');
        let name = fields.next()?;
        let id: u32 = fields.nth(1)?.parse().ok()?;
        (id == gid).then(|| name.to_owned())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_names_come_from_the_group_file() {
        let groups = "root:x:0:\n# comment\ndq-admittance:x:998:alice,bob\nbad line\n";
        assert_eq!(group_name(groups, 998).as_deref(), Some("dq-admittance"));
        assert_eq!(group_name(groups, 0).as_deref(), Some("root"));
        assert_eq!(group_name(groups, 5), None);
    }

    #[test]
    fn client_errors_say_what_to_do() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("none.sock");
        let e = request(&path, "status").unwrap_err().to_string();
        assert_eq!(e, format!("no daemon is listening on {}", path.display()));
        let denied = connect_error(&path, &std::io::ErrorKind::PermissionDenied.into());
        assert!(
            denied
                .to_string()
                .starts_with("permission denied: you are not in group"),
            "{denied}"
        );
    }
}
