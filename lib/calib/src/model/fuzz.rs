//! Property tests (issue 10): the calibration-file parser never panics, whatever JSON it
//! is given, and anything it accepts can be applied without a panic.

use super::*;
use proptest::prelude::*;
use serde_json::Value;

const KEYS: &[&str] = &[
    "K_a",
    "R_a",
    "b_a",
    "K_g",
    "R_g",
    "K_ga",
    "b_g",
    "cal_type",
    "_format_version",
    "acc_unit",
    "gyr_unit",
    "gyro_unit",
    "from_acc_unit",
    "from_gyr_unit",
    "acc",
    "gyr",
    "mag",
    "bias",
    "matrix",
    "hard_iron",
    "g_sensitivity",
];

fn json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        prop_oneof![any::<f64>(), -2.0..2.0f64, Just(0.0), Just(1.0)]
            .prop_map(|x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)),
        prop_oneof![
            Just("m/s^2".to_owned()),
            Just("deg/s".to_owned()),
            Just("a.u.".to_owned()),
            Just("2.0.0".to_owned()),
            Just("Ferraris".to_owned()),
            "\\PC{0,6}"
        ]
        .prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 64, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(Value::Array),
            prop::collection::vec((prop::sample::select(KEYS), inner), 0..8)
                .prop_map(|kv| Value::Object(kv.into_iter().map(|(k, v)| (k.to_owned(), v)).collect())),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]
    #[test]
    fn calibration_parser_never_panics(v in json()) {
        if let Ok(c) = Calibration::from_value(&v, "fuzz.json") {
            let ap = c.applier();
            let (a, g) = ap.apply_si([1.0, -2.0, 9.81], [0.1, 0.2, -0.3]);
            prop_assert!(a.iter().chain(g.iter()).all(|x| !x.is_nan()));
        }
    }

    #[test]
    fn well_formed_files_with_any_numbers_never_panic(
        m in prop::array::uniform9(prop_oneof![any::<f64>(), -2.0..2.0f64, Just(0.0)]),
        b in prop::array::uniform3(any::<f64>()),
        x in prop::array::uniform3(any::<f64>()),
    ) {
        let num = |x: f64| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number);
        let mat = Value::Array((0..3).map(|i| Value::Array((0..3).map(|j| num(m[3 * i + j])).collect())).collect());
        let vec = Value::Array(b.iter().map(|x| num(*x)).collect());
        let v = serde_json::json!({"acc": {"bias": vec, "matrix": mat}, "gyr": {"bias": [0,0,0], "matrix": mat}});
        if let Ok(c) = Calibration::from_value(&v, "fuzz.json") {
            let _ = c.applier().apply_si(x, x);
        }
    }

    #[test]
    fn regions_parser_never_panics(v in json(), n in 0usize..100) {
        let _ = crate::fit::Regions::from_json(&v, n, "r.json");
    }
}
