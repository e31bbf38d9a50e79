//! The methods: what each does in the two calls of an iteration of the
//! [driver](crate::driver) — `direction` and `step` — plus its `start` and
//! `finish` ([`Algorithm`]). Everything else (the loop, stopping rule,
//! counting, records, timers, observer, workspace) they share; each
//! method's file also says how much memory it needs per knot and whether its
//! buffers depend on the horizon.
//!
//! Adding a method: its file here implementing [`Algorithm`], a variant of
//! [`Method`](crate::Method) with its name (`options.rs`), and a line in
//! [`build`] (docs/architecture.md lists every edit). Tests, benchmarks,
//! `table1` and the Python bindings read [`Method::ALL`](crate::Method::ALL).

use crate::driver::Boxed;
use crate::error::Error;
use crate::options::Method;
use crate::problem::{Cost, Dynamics};
use crate::stages::backward_pass::Expansion;
use crate::workspace::Workspace;

mod cgd;
mod ilqg;
mod ilqr;
mod ilqr_paper;
mod ode;

/// Makes `method`'s state for the problem of `ws`, after checking that it
/// fits in memory.
pub(crate) fn build<D: Dynamics, C: Cost>(
    method: Method,
    ws: &Workspace,
) -> Result<Boxed<D, C>, Error> {
    Ok(match method {
        Method::Ilqr => Box::new(ilqr::Ilqr::new(Expansion::GaussNewton)),
        Method::Ddp => Box::new(ilqr::Ilqr::new(Expansion::SecondOrder)),
        Method::Ilqg => Box::new(ilqg::Ilqg::new()),
        Method::IlqrPaper => Box::new(ilqr_paper::IlqrPaper::new(ws)?),
        Method::Cgd => Box::new(cgd::Cgd::new(ws)?),
        Method::Ode => Box::new(ode::Ode::new(ws)?),
    })
}

/// Checks that `per_knot` f64 values for each of the N + 1 knots of `ws`'s
/// problem fit in memory: a method's own buffers, before it makes them.
pub(crate) fn check_memory(ws: &Workspace, per_knot: usize) -> Result<(), Error> {
    let d = ws.dims;
    crate::memory::check(
        crate::memory::mul_add(d.horizon + 1, per_knot, 0),
        d.horizon,
        d.n,
        d.m,
    )
}
