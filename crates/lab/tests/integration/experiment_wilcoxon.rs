//! The rank-sum test against scipy.stats.mannwhitneyu reference values
//! (tests/fixtures/wilcoxon_scipy.json, made by tools/fixtures/wilcoxon_scipy.py).

use dq_lab::experiment::wilcoxon::{RankSumMethod, rank_sum_test};

#[test]
fn p_values_match_scipy() {
    let text = include_str!("../fixtures/wilcoxon_scipy.json");
    let fixture: serde_json::Value = serde_json::from_str(text).expect("fixture is JSON");
    let cases = fixture["cases"].as_array().expect("cases array");
    assert!(cases.len() >= 8);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let sample = |key: &str| -> Vec<f64> {
            case[key]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        };
        let (a, b) = (sample("a"), sample("b"));
        let result = rank_sum_test(&a, &b).unwrap();
        let method = match case["method"].as_str().unwrap() {
            "exact" => RankSumMethod::Exact,
            _ => RankSumMethod::NormalApproximation,
        };
        assert_eq!(result.method, method, "{name}");
        assert_eq!(result.w, case["w"].as_f64().unwrap(), "{name}: W");
        let expected = case["p_value"].as_f64().unwrap();
        let relative = (result.p_value - expected).abs() / expected;
        assert!(
            relative < 1e-9,
            "{name}: p = {} but scipy gives {expected}",
            result.p_value
        );
    }
}

#[test]
fn swapping_the_samples_keeps_p_and_mirrors_w() {
    let a = [0.3, 1.2, 2.2, 0.1, 5.0, 0.7];
    let b = [2.5, 3.1, 0.9, 4.4, 6.0];
    let ab = rank_sum_test(&a, &b).unwrap();
    let ba = rank_sum_test(&b, &a).unwrap();
    assert_eq!(ab.p_value, ba.p_value);
    assert_eq!(ab.w + ba.w, (a.len() * b.len()) as f64);
}
