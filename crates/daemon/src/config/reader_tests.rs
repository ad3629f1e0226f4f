//! Unit tests of the TOML reader (line numbers, number forms).

use super::*;

#[test]
fn line_index_is_one_based() {
    let idx = LineIndex::new("a = 1\nb = 2\n\nc = 3");
    assert_eq!(idx.line(0), 1);
    assert_eq!(idx.line(6), 2);
    assert_eq!(idx.line(12), 3);
    assert_eq!(idx.line(13), 4);
}

#[test]
fn numbers_cover_toml_forms() {
    let doc =
        DeTable::parse("a = 1_000\nb = 0x10\nc = -2.5e3\nd = nan\ne = -inf\nf = 1_0.5").unwrap();
    let get = |k: &str| {
        let (_, v) = doc
            .get_ref()
            .iter()
            .find(|(key, _)| key.get_ref().as_ref() == k)
            .unwrap();
        number_of(v.get_ref())
    };
    assert_eq!(get("a"), Some(1000.0));
    assert_eq!(get("b"), Some(16.0));
    assert_eq!(get("c"), Some(-2500.0));
    assert!(get("d").unwrap().is_nan());
    assert_eq!(get("e"), Some(f64::NEG_INFINITY));
    assert_eq!(get("f"), Some(10.5));
}
