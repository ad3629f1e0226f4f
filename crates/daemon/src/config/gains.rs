//! Gains: the file's matrices checked by the controller's own [`control::Gains::new`], one
//! matrix at a time so every bad matrix is reported, with the controller's matrix names
//! mapped back to configuration keys and the reason spelled out (which leading minor).

use control::{GainError, GainSpec, Gains, Options};
use dq::{Matrix3, Matrix6, Vector7};
use nalgebra::SMatrix;

use super::keys::Sink;
use super::physical::MAX_GAIN;

/// The configuration key holding the controller's matrix or field `name`.
pub(crate) fn config_key(name: &str) -> Option<&'static str> {
    Some(match name {
        "inertia" => "admittance.inertia",
        "mass" => "admittance.mass_kg",
        "B_d" => "admittance.damping",
        "K_p" => "admittance.stiffness_translation",
        "K_phi" => "admittance.stiffness_rotation",
        "K_P" => "inner_loop.k_p",
        "K_D" => "inner_loop.k_d",
        "k_dis" => "inner_loop.k_dis",
        "joint_velocity" => "limits.joint_velocity",
        "joint_acceleration" => "limits.joint_acceleration",
        "singularity.threshold" => "inner_loop.singular_threshold",
        "singularity.max_damping" => "inner_loop.max_damping",
        _ => return None,
    })
}

/// The gain fields as read (each `None` if missing or already reported).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct GainInputs {
    pub(crate) inertia: Option<Matrix3>,
    pub(crate) mass: Option<f64>,
    pub(crate) damping: Option<Matrix6>,
    pub(crate) k_p: Option<Matrix3>,
    pub(crate) k_phi: Option<Matrix3>,
    pub(crate) inner_k_p: Option<Matrix6>,
    pub(crate) inner_k_d: Option<Matrix6>,
    pub(crate) k_dis: Option<f64>,
    pub(crate) singular_threshold: Option<f64>,
    pub(crate) max_damping: Option<f64>,
    pub(crate) joint_velocity: Option<Vector7>,
    pub(crate) joint_acceleration: Option<Vector7>,
    pub(crate) options: Option<Options>,
}

/// Checks every present field (each against otherwise-valid gains, so each bad one is
/// reported), then the whole set. `None` if anything is missing or wrong.
pub(crate) fn validate(inputs: &GainInputs, sink: &mut Sink) -> Option<Gains> {
    let base = GainSpec::paper();
    let mut spec = base;
    let mut complete = true;
    let mut ok = magnitudes(inputs, sink);
    macro_rules! field {
        ($input:expr, $($path:ident).+, $describe:expr) => {
            match $input {
                Some(value) => {
                    let mut one = base;
                    one.$($path).+ = value;
                    spec.$($path).+ = value;
                    if let Err(e) = Gains::new(one) {
                        report(&e, $describe(&value), sink);
                        ok = false;
                    }
                }
                None => complete = false,
            }
        };
    }
    field!(inputs.inertia, admittance.inertia, Detail::matrix);
    field!(inputs.mass, admittance.mass, Detail::none);
    field!(inputs.damping, admittance.damping, Detail::matrix);
    field!(inputs.k_p, admittance.k_p, Detail::matrix);
    field!(inputs.k_phi, admittance.k_phi, Detail::matrix);
    field!(inputs.inner_k_p, inner.k_p, Detail::matrix);
    field!(inputs.inner_k_d, inner.k_d, Detail::matrix);
    field!(inputs.k_dis, inner.k_dis, Detail::none);
    field!(
        inputs.singular_threshold,
        singularity.threshold,
        Detail::none
    );
    field!(inputs.max_damping, singularity.max_damping, Detail::none);
    field!(inputs.joint_velocity, limits.joint_velocity, Detail::joints);
    field!(
        inputs.joint_acceleration,
        limits.joint_acceleration,
        Detail::joints
    );
    match inputs.options {
        Some(o) => spec.options = o,
        None => complete = false,
    }
    if !(complete && ok) {
        return None;
    }
    match Gains::new(spec) {
        Ok(g) => Some(g),
        Err(e) => {
            report(&e, Detail::None, sink);
            None
        }
    }
}

/// Every gain entry at most [`MAX_GAIN`] in magnitude (so the derived figures stay finite);
/// false after reporting the ones that are not.
fn magnitudes(inputs: &GainInputs, sink: &mut Sink) -> bool {
    let largest = [
        ("admittance.inertia", inputs.inertia.map(|m| m.amax())),
        ("admittance.mass_kg", inputs.mass.map(f64::abs)),
        ("admittance.damping", inputs.damping.map(|m| m.amax())),
        (
            "admittance.stiffness_translation",
            inputs.k_p.map(|m| m.amax()),
        ),
        (
            "admittance.stiffness_rotation",
            inputs.k_phi.map(|m| m.amax()),
        ),
        ("inner_loop.k_p", inputs.inner_k_p.map(|m| m.amax())),
        ("inner_loop.k_d", inputs.inner_k_d.map(|m| m.amax())),
        ("inner_loop.k_dis", inputs.k_dis.map(f64::abs)),
        (
            "inner_loop.singular_threshold",
            inputs.singular_threshold.map(f64::abs),
        ),
        ("inner_loop.max_damping", inputs.max_damping.map(f64::abs)),
    ];
    let mut ok = true;
    for (key, value) in largest {
        if let Some(x) = value
            && x > MAX_GAIN
        {
            sink.error(
                key,
                format!("every entry must be at most {MAX_GAIN:e} in magnitude, found {x:e}"),
            );
            ok = false;
        }
    }
    ok
}

/// Extra facts for the message (computed from the value the controller refused).
#[derive(Debug, Clone)]
enum Detail {
    None,
    /// Leading principal minors and the largest asymmetric pair.
    Matrix {
        minors: Vec<f64>,
        asymmetric: Option<(usize, usize, f64, f64)>,
    },
    /// Index of the first joint value that is not > 0.
    Joint(Option<(usize, f64)>),
}

impl Detail {
    fn none<T>(_: &T) -> Self {
        Self::None
    }

    fn matrix<const N: usize>(m: &SMatrix<f64, N, N>) -> Self {
        let sym = (m + m.transpose()) * 0.5;
        let minors = (1..=N)
            .map(|k| sym.view((0, 0), (k, k)).clone_owned().determinant())
            .collect();
        let mut asymmetric: Option<(usize, usize, f64, f64)> = None;
        for r in 0..N {
            for c in r + 1..N {
                let gap = (m[(r, c)] - m[(c, r)]).abs();
                if gap > 0.0
                    && asymmetric
                        .is_none_or(|(r0, c0, _, _)| gap > (m[(r0, c0)] - m[(c0, r0)]).abs())
                {
                    asymmetric = Some((r, c, m[(r, c)], m[(c, r)]));
                }
            }
        }
        Self::Matrix { minors, asymmetric }
    }

    fn joints(v: &Vector7) -> Self {
        Self::Joint(
            v.iter()
                .copied()
                .enumerate()
                .find(|(_, x)| x.is_nan() || *x <= 0.0),
        )
    }
}

fn report(e: &GainError, detail: Detail, sink: &mut Sink) {
    let (name, message) = match (*e, &detail) {
        (GainError::NotFinite { matrix }, _) => (matrix, "must be finite".to_owned()),
        (GainError::NotSymmetric { matrix, asymmetry }, Detail::Matrix { asymmetric, .. }) => {
            let what = match asymmetric {
                Some((r, c, a, b)) => format!(": [{r}][{c}] is {a:?} but [{c}][{r}] is {b:?}"),
                None => String::new(),
            };
            (
                matrix,
                format!("must be symmetric{what} (relative asymmetry {asymmetry:e})"),
            )
        }
        (GainError::NotSymmetric { matrix, asymmetry }, _) => (
            matrix,
            format!("must be symmetric (relative asymmetry {asymmetry:e})"),
        ),
        (GainError::NotPositiveDefinite { matrix }, Detail::Matrix { minors, .. }) => {
            let why = match minors.iter().enumerate().find(|(_, d)| **d <= 0.0) {
                Some((k, d)) => format!("leading minor {} is {d:?}", k + 1),
                None => "the Cholesky factorisation fails".to_owned(),
            };
            (
                matrix,
                format!("must be symmetric positive definite: {why}"),
            )
        }
        (GainError::NotPositiveDefinite { matrix }, _) => {
            (matrix, "must be symmetric positive definite".to_owned())
        }
        (GainError::NotPositive { field, .. }, Detail::Joint(Some((i, x)))) => (
            field,
            format!(
                "must be > 0 for every joint: joint {} ({}) is {x:?}",
                i + 1,
                kinematics::JOINT_NAMES[*i]
            ),
        ),
        (GainError::NotPositive { field, value }, _) => {
            (field, format!("must be > 0, found {value:?}"))
        }
        (GainError::Negative { field, value }, _) => {
            (field, format!("must be >= 0, found {value:?}"))
        }
        (other, _) => ("", format!("gains refused: {other}")),
    };
    match config_key(name) {
        Some(key) => sink.error(key, message),
        None => sink.issues.push(super::ConfigIssue::new(
            "",
            None,
            format!("{name}: {message}"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_inputs() -> GainInputs {
        let s = GainSpec::paper();
        GainInputs {
            inertia: Some(s.admittance.inertia),
            mass: Some(s.admittance.mass),
            damping: Some(s.admittance.damping),
            k_p: Some(s.admittance.k_p),
            k_phi: Some(s.admittance.k_phi),
            inner_k_p: Some(s.inner.k_p),
            inner_k_d: Some(s.inner.k_d),
            k_dis: Some(s.inner.k_dis),
            singular_threshold: Some(s.singularity.threshold),
            max_damping: Some(s.singularity.max_damping),
            joint_velocity: Some(s.limits.joint_velocity),
            joint_acceleration: Some(s.limits.joint_acceleration),
            options: Some(s.options),
        }
    }

    #[test]
    fn paper_gains_pass_and_equal_the_controllers() {
        let mut sink = Sink::default();
        assert_eq!(validate(&paper_inputs(), &mut sink), Some(Gains::paper()));
        assert!(sink.issues.is_empty());
    }

    #[test]
    fn every_bad_matrix_is_reported_with_its_key_and_reason() {
        let mut inputs = paper_inputs();
        inputs.k_p = Some(Matrix3::new(80.0, 0.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 80.0));
        let mut b = Matrix6::identity() * 300.0;
        b[(0, 1)] = 5.0;
        inputs.damping = Some(b);
        inputs.k_dis = Some(-1.0);
        let mut v = Vector7::repeat(0.2);
        v[3] = 0.0;
        inputs.joint_velocity = Some(v);
        let mut sink = Sink::default();
        assert_eq!(validate(&inputs, &mut sink), None);
        let by_key = |k: &str| -> Vec<String> {
            sink.issues
                .iter()
                .filter(|i| i.key == k)
                .map(|i| i.message.clone())
                .collect()
        };
        assert_eq!(
            by_key("admittance.stiffness_translation"),
            ["must be symmetric positive definite: leading minor 2 is -240.0"]
        );
        assert!(
            by_key("admittance.damping")[0]
                .starts_with("must be symmetric: [0][1] is 5.0 but [1][0] is 0.0")
        );
        assert_eq!(by_key("inner_loop.k_dis"), ["must be >= 0, found -1.0"]);
        assert_eq!(
            by_key("limits.joint_velocity"),
            ["must be > 0 for every joint: joint 4 (A3) is 0.0"]
        );
        assert_eq!(sink.issues.len(), 4);
    }

    #[test]
    fn every_controller_name_maps_to_a_schema_key() {
        for name in [
            "inertia",
            "mass",
            "B_d",
            "K_p",
            "K_phi",
            "K_P",
            "K_D",
            "k_dis",
            "joint_velocity",
            "joint_acceleration",
            "singularity.threshold",
            "singularity.max_damping",
        ] {
            let key = config_key(name).unwrap();
            assert!(super::super::schema::find_dotted(key).is_some(), "{key}");
        }
    }
}
