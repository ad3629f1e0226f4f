//! Range-checked getters of [`Section`] (the physical bounds of `super::physical`).

use nalgebra::SVector;

use super::reader::Section;

impl Section<'_, '_> {
    /// A finite number in `lo..=hi`; `unit` (with its leading space) for the message.
    pub(crate) fn number_in(&mut self, name: &str, lo: f64, hi: f64, unit: &str) -> Option<f64> {
        self.number_where(
            name,
            |x| (lo..=hi).contains(&x),
            &format!("must be within {lo}..={hi}{unit}"),
        )
    }

    /// A finite number in `(0, hi]`.
    pub(crate) fn positive_at_most(&mut self, name: &str, hi: f64, unit: &str) -> Option<f64> {
        self.number_where(
            name,
            |x| x > 0.0 && x <= hi,
            &format!("must be > 0 and at most {hi}{unit}"),
        )
    }

    /// `N` finite numbers, each at most `max` in magnitude (an offset, a position).
    pub(crate) fn offset<const N: usize>(
        &mut self,
        name: &str,
        max: f64,
        unit: &str,
    ) -> Option<SVector<f64, N>> {
        let v = self.vector::<N>(name)?;
        if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| x.abs() > max) {
            self.error(
                name,
                format!("element [{i}] must be within -{max}..={max}{unit}, found {x}"),
            );
            return None;
        }
        Some(v)
    }
}
