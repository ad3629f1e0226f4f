//! docs/operations.md's reload table lists every configuration key with the class the code
//! applies, and the shipped file holds every key the schema knows.

use dq_admittance::config::schema::{KEYS, ReloadClass};
use dq_admittance::config::{Config, SHIPPED_CONFIG};

const OPERATIONS: &str = include_str!("../../../../docs/operations.md");

#[test]
fn reload_table_matches_the_schema() {
    let rows: Vec<(&str, &str)> = OPERATIONS
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once("` | "))
        .map(|(key, rest)| (key, rest.trim_end_matches(" |").trim()))
        .collect();
    assert_eq!(rows.len(), KEYS.len(), "one row per key");
    for (spec, (key, class)) in KEYS.iter().zip(&rows) {
        assert_eq!(spec.key, *key, "table order follows the schema");
        let expected = match spec.reload {
            ReloadClass::Live => "live",
            ReloadClass::Restart => "restart",
        };
        assert!(
            class.starts_with(expected),
            "{key}: table says {class:?}, code says {expected}"
        );
    }
}

#[test]
fn shipped_file_sets_every_key() {
    assert!(Config::shipped().is_ok());
    let doc: toml::Table = SHIPPED_CONFIG.parse().unwrap();
    for spec in KEYS {
        let (section, name) = spec.key.split_once('.').unwrap();
        assert!(
            doc.get(section).and_then(|s| s.get(name)).is_some(),
            "{} missing from config/dq-admittance.toml",
            spec.key
        );
    }
}
