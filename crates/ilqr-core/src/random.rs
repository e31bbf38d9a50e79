//! The random numbers of the crate: splitmix64 uniforms (random initial
//! controls) and the standard normals of simulated trials, shared by
//! [`simulate`](crate::simulate()) and iLQG's sampled objective so that
//! both draw the same trials from the same seed.

/// Unit values i.i.d. uniform in `[0, 1)` from a splitmix64 generator
/// seeded with `seed` (the top 53 bits of each output).
pub(crate) fn splitmix_units(seed: u64) -> impl Iterator<Item = f64> {
    let mut state = seed;
    std::iter::repeat_with(move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    })
}

/// The seed of trial `trial`'s generator: `seed` and the trial index mixed
/// by the splitmix64 finaliser, so that the streams of neighbouring trials
/// (or seeds) do not overlap.
pub(crate) fn trial_seed(seed: u64, trial: u64) -> u64 {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    mix(seed ^ mix(trial.wrapping_mul(0xD1B5_4A32_D192_ED03).wrapping_add(1)))
}

/// Standard normals by the Box–Muller transform of a uniform stream, both
/// values of each pair used.
pub(crate) struct Normals<I> {
    units: I,
    spare: Option<f64>,
}

/// The normals of trial `t` of a run seeded `seed`
/// ([`simulate`](crate::simulate())'s).
pub(crate) fn trial_normals(seed: u64, t: u64) -> Normals<impl Iterator<Item = f64>> {
    Normals::from_seed(trial_seed(seed, t))
}

impl Normals<()> {
    /// The normals of the splitmix64 stream seeded `seed`.
    pub(crate) fn from_seed(seed: u64) -> Normals<impl Iterator<Item = f64>> {
        Normals {
            units: splitmix_units(seed),
            spare: None,
        }
    }
}

impl<I: Iterator<Item = f64>> Normals<I> {
    pub(crate) fn next(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 − u ∈ (0, 1]: the logarithm is finite
        let u1 = 1.0 - self.units.next().unwrap_or(0.5);
        let u2 = self.units.next().unwrap_or(0.5);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}
