//! Parameters by name: one table per parameter struct —
//! [`PendulumParams::FIELDS`](crate::PendulumParams::FIELDS),
//! [`ArmParams::FIELDS`](crate::ArmParams::FIELDS),
//! [`MuscleParams::FIELDS`](crate::MuscleParams::FIELDS) and
//! [`TensionParams::FIELDS`](crate::TensionParams::FIELDS) — so that
//! bindings and configuration readers take, show and list the parameters
//! without naming them again.
//!
//! ```
//! use biomech_models::PendulumParams;
//! let mut p = PendulumParams::default();
//! let gravity = PendulumParams::FIELDS.iter().find(|f| f.name() == "gravity").unwrap();
//! gravity.set(&mut p, &[3.7])?;
//! assert_eq!(p.gravity, 3.7);
//! assert_eq!(gravity.get(&p), vec![3.7]);
//! assert!(gravity.shape().is_empty()); // a number
//! # Ok::<(), biomech_models::BiomechError>(())
//! ```

use crate::error::BiomechError;

/// One named parameter of the parameter struct `P`: a number (shape `[]`)
/// or an array (shape `[2]`, `[2, 2]`, `[6, 2, 3]`, ...), read and written
/// as its values in row-major order. The name is the struct field's.
///
/// [`Param::set`] checks only the number of values; the ranges are checked
/// when a model is built from the parameters (`validate`).
#[derive(Debug, Clone, Copy)]
pub struct Param<P> {
    name: &'static str,
    shape: &'static [usize],
    read: fn(&P) -> Vec<f64>,
    write: fn(&mut P, &[f64]),
}

impl<P> Param<P> {
    /// A parameter; `write` receives exactly `shape`'s number of values.
    pub(crate) const fn new(
        name: &'static str,
        shape: &'static [usize],
        read: fn(&P) -> Vec<f64>,
        write: fn(&mut P, &[f64]),
    ) -> Self {
        Self {
            name,
            shape,
            read,
            write,
        }
    }

    /// The parameter's name (its field's name).
    pub const fn name(&self) -> &'static str {
        self.name
    }

    /// Its shape: `[]` for a number.
    pub const fn shape(&self) -> &'static [usize] {
        self.shape
    }

    /// Its number of values (1 for a number).
    pub fn size(&self) -> usize {
        self.shape.iter().product()
    }

    /// Its values in `params`, row-major.
    pub fn get(&self, params: &P) -> Vec<f64> {
        (self.read)(params)
    }

    /// Sets it in `params` to `values` (row-major, [`Param::size`] of them;
    /// otherwise a [`BiomechError::Dimension`] naming it).
    pub fn set(&self, params: &mut P, values: &[f64]) -> Result<(), BiomechError> {
        if values.len() != self.size() {
            return Err(BiomechError::Dimension {
                what: self.name,
                expected: self.size(),
                got: values.len(),
            });
        }
        (self.write)(params, values);
        Ok(())
    }
}

/// Copies `src` into `dst` as far as both go.
pub(crate) fn copy(dst: &mut [f64], src: &[f64]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// The [`Param`] of a field that is a number.
macro_rules! number {
    ($field:ident) => {
        $crate::params::Param::new(
            stringify!($field),
            &[],
            |p| vec![p.$field],
            |p, v| $crate::params::copy(std::slice::from_mut(&mut p.$field), v),
        )
    };
}

/// The [`Param`] of a field that is an array of numbers of the given shape
/// (row-major, as the field stores it).
macro_rules! array {
    ($field:ident, $shape:expr) => {
        $crate::params::Param::new(
            stringify!($field),
            &$shape,
            |p| p.$field.to_vec(),
            |p, v| $crate::params::copy(&mut p.$field, v),
        )
    };
}

pub(crate) use {array, number};

#[cfg(test)]
mod tests {
    use crate::{ArmParams, MuscleParams, PendulumParams, TensionParams};

    use super::Param;

    fn check<P: Clone + PartialEq + std::fmt::Debug>(table: &[Param<P>], default: P) {
        for (i, f) in table.iter().enumerate() {
            assert!(
                table[..i].iter().all(|g| g.name() != f.name()),
                "{} twice",
                f.name()
            );
            let v = f.get(&default);
            assert_eq!(v.len(), f.size(), "{}", f.name());
            // writing back what was read changes nothing; writing other
            // values changes exactly what is read back
            let mut p = default.clone();
            f.set(&mut p, &v).unwrap();
            assert_eq!(p, default, "{}", f.name());
            let other: Vec<f64> = (0..v.len()).map(|k| 100.0 + k as f64).collect();
            f.set(&mut p, &other).unwrap();
            assert_eq!(f.get(&p), other, "{}", f.name());
            assert_ne!(p, default, "{}", f.name());
            for g in table.iter().filter(|g| g.name() != f.name()) {
                assert_eq!(
                    g.get(&p),
                    g.get(&default),
                    "{} moved {}",
                    f.name(),
                    g.name()
                );
            }
            assert!(f.set(&mut p, &other[1..]).is_err());
        }
    }

    #[test]
    fn every_table_reads_and_writes_its_own_field() {
        check(&PendulumParams::FIELDS, PendulumParams::default());
        check(&ArmParams::FIELDS, ArmParams::default());
        check(&MuscleParams::FIELDS, MuscleParams::default());
        check(&TensionParams::FIELDS, TensionParams::default());
    }

    #[test]
    fn muscle_arm_names_are_unique_across_its_tables() {
        let mut names: Vec<&str> = ArmParams::FIELDS.iter().map(|f| f.name()).collect();
        names.extend(MuscleParams::FIELDS.iter().map(|f| f.name()));
        names.extend(TensionParams::FIELDS.iter().map(|f| f.name()));
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
        assert_eq!(n, 5 + 9 + 16);
    }
}
