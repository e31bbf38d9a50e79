//! The choice of discretizer ([`Integrator`]) and how a continuous system
//! is discretized ([`Scheme`]), shared by the system's interface
//! ([`crate::problem::dynamics`]) and the discretizers
//! ([`crate::problem::integrators`]).

use crate::error::Error;

/// The choice of discretizer, for code that picks one at run time (the
/// paper's problem builders, the Python bindings).
///
/// ```
/// use ilqr_core::Integrator;
/// assert_eq!(Integrator::default(), Integrator::Euler);
/// assert_eq!("rk4".parse::<Integrator>().unwrap(), Integrator::Rk4);
/// for i in Integrator::ALL {
///     assert_eq!(i.name().parse::<Integrator>().unwrap(), i);
/// }
/// assert!("leapfrog".parse::<Integrator>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Integrator {
    /// Explicit Euler `x + dt F(x, u)`, the discretization of the paper's
    /// problems (default).
    #[default]
    Euler,
    /// Classic fourth-order Runge–Kutta.
    Rk4,
    /// Semi-implicit (symplectic) Euler on the mechanical state, as
    /// Crocoddyl and MuJoCo integrate; extra states (activations) use
    /// explicit Euler.
    SemiImplicitEuler,
}

impl Integrator {
    /// Every integrator, in a fixed order.
    pub const ALL: [Integrator; 3] = [
        Integrator::Euler,
        Integrator::Rk4,
        Integrator::SemiImplicitEuler,
    ];

    /// The integrator's name: `"euler"`, `"rk4"`, `"semi-implicit-euler"`.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Rk4 => "rk4",
            Integrator::SemiImplicitEuler => "semi-implicit-euler",
        }
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Integrator {
    type Err = Error;
    /// Parses a name of [`Integrator::name`] (case-insensitive, `_` for `-`).
    fn from_str(s: &str) -> Result<Self, Error> {
        let key = s.to_ascii_lowercase().replace('_', "-");
        Integrator::ALL
            .into_iter()
            .find(|i| i.name() == key)
            .ok_or_else(|| Error::Invalid {
                what: "integrator",
                reason: format!(
                    "unknown integrator {s:?}; expected one of {}",
                    crate::error::quoted_list(Integrator::ALL.iter().map(|i| i.name()))
                ),
            })
    }
}

/// How a continuous system is discretized, as its
/// [`ContinuousDynamics::closed_loop_rollout`](crate::ContinuousDynamics::closed_loop_rollout)
/// must step it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scheme {
    /// The integrator.
    pub integrator: Integrator,
    /// The time step.
    pub dt: f64,
    /// The number of positions (semi-implicit Euler; 0 otherwise).
    pub nq: usize,
}
