//! Memory checks before the large allocations of a solve, so that a
//! horizon too long for the machine is an error naming it instead of an
//! abort in the allocator.

use crate::error::Error;

/// Bytes of `floats` f64 values, if that does not overflow.
fn bytes(floats: Option<usize>) -> Option<u64> {
    floats.and_then(|f| u64::try_from(f).ok()?.checked_mul(8))
}

/// The memory the system can still give, from `/proc/meminfo` where it
/// exists (Linux); `None` elsewhere.
fn available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Checks that buffers of `floats` f64 values in total (`None`: the count
/// overflowed) fit in the available memory; the error names the horizon,
/// which is what makes them large.
pub(crate) fn check(
    floats: Option<usize>,
    horizon: usize,
    n: usize,
    m: usize,
) -> Result<(), Error> {
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    let reason = match (bytes(floats), available()) {
        (None, _) => format!(
            "a solver for {horizon} steps of n = {n} states and m = {m} controls would need \
             more memory than can be addressed"
        ),
        (Some(need), Some(have)) if need > have => format!(
            "a solver for {horizon} steps of n = {n} states and m = {m} controls needs about \
             {:.1} GiB of memory, but only {:.1} GiB are available",
            gib(need),
            gib(have)
        ),
        _ => return Ok(()),
    };
    Err(Error::Invalid {
        what: "horizon",
        reason,
    })
}

/// Checks that `floats` f64 values (`None`: the count overflowed) fit in
/// the available memory; the error names the argument `what` that asked for
/// them.
pub(crate) fn check_values(what: &'static str, floats: Option<usize>) -> Result<(), Error> {
    let reason = match (bytes(floats), available()) {
        (None, _) => "asks for more values than can be addressed".to_string(),
        (Some(need), Some(have)) if need > have => format!(
            "asks for {need} bytes of values, but only {have} bytes of memory are available"
        ),
        _ => return Ok(()),
    };
    Err(Error::Invalid { what, reason })
}

/// `a · b + c` without overflow.
pub(crate) fn mul_add(a: usize, b: usize, c: usize) -> Option<usize> {
    a.checked_mul(b)?.checked_add(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overflow_and_huge_requests_name_the_horizon() {
        match check(None, usize::MAX, 2, 1) {
            Err(Error::Invalid {
                what: "horizon",
                reason,
            }) => {
                assert!(reason.contains("addressed"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        if available().is_some() {
            match check(Some(usize::MAX / 16), 1 << 60, 2, 1) {
                Err(Error::Invalid {
                    what: "horizon",
                    reason,
                }) => {
                    assert!(reason.contains("GiB"), "{reason}")
                }
                other => panic!("{other:?}"),
            }
        }
        assert!(check(Some(1000), 10, 2, 1).is_ok());
    }

    #[test]
    fn too_many_values_name_the_argument() {
        assert!(matches!(
            check_values("count", None),
            Err(Error::Invalid { what: "count", .. })
        ));
        if available().is_some() {
            assert!(matches!(
                check_values("count", Some(usize::MAX / 16)),
                Err(Error::Invalid { what: "count", .. })
            ));
        }
        assert!(check_values("count", Some(1000)).is_ok());
    }
}
