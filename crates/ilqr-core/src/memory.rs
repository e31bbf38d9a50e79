//! Memory checks before the large allocations of a solve, so that a
//! horizon too long for the machine is an error naming it instead of an
//! abort in the allocator.
//!
//! What a process may still allocate is the least of three headrooms
//! (Linux; elsewhere none is known and the allocations are only fallible):
//! the system's available memory (`MemAvailable` of `/proc/meminfo`), the
//! address space left under the process's limit (`RLIMIT_AS`, `ulimit -v`:
//! the soft limit of `/proc/self/limits` less `VmSize` of
//! `/proc/self/status`) and the memory left in its control group (cgroup v2
//! `memory.max` less `memory.current`, v1 `memory.limit_in_bytes` less
//! `memory.usage_in_bytes`, at the group of `/proc/self/cgroup` and each of
//! its ancestors), each limit's headroom less 32 MiB kept for the small
//! allocations that follow. Reading the files keeps the check free of a `libc`
//! dependency. The large buffers themselves are then reserved fallibly
//! ([`zeros`], [`reserve`]): a request the check let through but the
//! allocator refuses is the same error, not an abort.

use crate::error::Error;

/// Bytes of `floats` f64 values, if that does not overflow.
fn bytes(floats: Option<usize>) -> Option<u64> {
    floats.and_then(|f| u64::try_from(f).ok()?.checked_mul(8))
}

/// The value in kiB of the `key:` line of a `/proc` status-like text, in bytes.
fn kib_field(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kib: u64 = line[key.len()..].split_whitespace().next()?.parse().ok()?;
    kib.checked_mul(1024)
}

/// The soft address-space limit of a `/proc/<pid>/limits` text (`None`:
/// unlimited or not found).
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// `limit − used` of a cgroup's limit and usage files' texts (`None`: no
/// limit, "max", or unreadable).
fn cgroup_headroom(limit: &str, used: &str) -> Option<u64> {
    let limit: u64 = limit.trim().parse().ok()?;
    let used: u64 = used.trim().parse().unwrap_or(0);
    Some(limit.saturating_sub(used))
}

/// The least headroom of the cgroups of a `/proc/self/cgroup` text, each
/// group's (and each ancestor's) files read by `read` (a path below
/// `/sys/fs/cgroup`).
fn cgroups_headroom(cgroups: &str, read: impl Fn(&str) -> Option<String>) -> Option<u64> {
    let mut least: Option<u64> = None;
    for line in cgroups.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = match (parts.next(), parts.next(), parts.next()) {
            (Some(id), Some(c), Some(p)) => (id, c, p),
            _ => continue,
        };
        let (dir, limit, used) = if controllers.is_empty() {
            ("", "memory.max", "memory.current")
        } else if controllers.split(',').any(|c| c == "memory") {
            ("memory", "memory.limit_in_bytes", "memory.usage_in_bytes")
        } else {
            continue;
        };
        // the group, its ancestors, and the mount's root (a container sees
        // its own group there)
        let mut path = path.trim_end_matches('/').to_string();
        loop {
            let base = format!("{dir}{path}");
            if let Some(l) = read(&format!("{base}/{limit}")) {
                let u = read(&format!("{base}/{used}")).unwrap_or_default();
                if let Some(h) = cgroup_headroom(&l, &u) {
                    least = Some(least.map_or(h, |s| s.min(h)));
                }
            }
            match path.rfind('/') {
                Some(i) => path.truncate(i),
                None => break,
            }
        }
    }
    least
}

/// Bytes of a process limit's headroom kept free for the small allocations
/// that follow a large request (a request that fills a limit exactly would
/// leave the next small one to abort).
const LIMIT_SLACK: u64 = 32 << 20;

/// The memory this process can still get: the least of the system's
/// available memory, the address space under its limit and its cgroup's
/// headroom (see the [module docs](self)); `None` if none is known.
pub(crate) fn available() -> Option<u64> {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let system = read("/proc/meminfo").and_then(|t| kib_field(&t, "MemAvailable:"));
    let address = read("/proc/self/limits")
        .and_then(|t| address_space_limit(&t))
        .map(|limit| {
            let size = read("/proc/self/status")
                .and_then(|t| kib_field(&t, "VmSize:"))
                .unwrap_or(0);
            limit.saturating_sub(size)
        });
    let group = read("/proc/self/cgroup")
        .and_then(|t| cgroups_headroom(&t, |p| read(&format!("/sys/fs/cgroup/{p}"))));
    // under a limit, room kept for what follows the large buffers (the
    // small allocations of the run, the results' wrappers)
    let kept = |h: u64| h.saturating_sub(LIMIT_SLACK);
    [system, address.map(kept), group.map(kept)]
        .into_iter()
        .flatten()
        .min()
}

/// Starts rayon's global pool if this thread is in no pool and it is not
/// running yet (it starts at its first use otherwise), so that its threads
/// exist before a memory check and the large buffers it lets through:
/// threads started after them may find no room for their stacks, and
/// rayon's lazy start panics then. A pool that cannot start is an error
/// naming `threads`.
pub(crate) fn start_threads() -> Result<(), Error> {
    if rayon::current_thread_index().is_some() {
        return Ok(());
    }
    match rayon::ThreadPoolBuilder::new().build_global() {
        // only an I/O error (no room for a thread) has a source; the others
        // say that the pool is running already
        Err(e) if std::error::Error::source(&e).is_some() => Err(Error::Invalid {
            what: "threads",
            reason: format!("could not start rayon's global pool of threads: {e}"),
        }),
        _ => Ok(()),
    }
}

/// The error of an allocation of `bytes` bytes that the allocator refused,
/// naming `what`.
fn refused(what: &'static str, bytes: u128) -> Error {
    Error::Invalid {
        what,
        reason: format!(
            "asks for {bytes} bytes of values, but the allocator could not give them (a memory \
             limit of the process or of the machine)"
        ),
    }
}

/// `len` zeros, reserved fallibly: a refusal is an error naming `what`.
pub(crate) fn zeros(what: &'static str, len: usize) -> Result<Vec<f64>, Error> {
    let mut v = reserve(what, len)?;
    v.resize(len, 0.0);
    Ok(v)
}

/// An empty vector with room for `len` values, reserved fallibly: a
/// refusal is an error naming `what`.
pub(crate) fn reserve<T>(what: &'static str, len: usize) -> Result<Vec<T>, Error> {
    let mut v = Vec::new();
    v.try_reserve_exact(len)
        .map_err(|_| refused(what, len as u128 * std::mem::size_of::<T>() as u128))?;
    Ok(v)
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

    #[test]
    fn the_process_limits_are_read() {
        let limits = "Limit                     Soft Limit           Hard Limit           Units\n\
                      Max stack size            8388608              unlimited            bytes\n\
                      Max address space         629145600            629145600            bytes\n";
        assert_eq!(address_space_limit(limits), Some(600 << 20));
        let unlimited =
            "Max address space         unlimited            unlimited            bytes\n";
        assert_eq!(address_space_limit(unlimited), None);
        assert_eq!(
            kib_field("Name:\tx\nVmSize:\t    3892 kB\n", "VmSize:"),
            Some(3892 * 1024)
        );
        assert_eq!(cgroup_headroom("max\n", "100\n"), None);
        assert_eq!(cgroup_headroom("1000\n", "300\n"), Some(700));
        assert_eq!(cgroup_headroom("1000\n", "3000\n"), Some(0));
    }

    #[test]
    fn the_least_cgroup_headroom_of_the_group_and_its_ancestors_counts() {
        let files = |p: &str| -> Option<String> {
            match p {
                "/a/b/memory.max" => Some("max".into()),
                "/a/memory.max" => Some("5000".into()),
                "/a/memory.current" => Some("1000".into()),
                "memory/c/memory.limit_in_bytes" => Some("9000".into()),
                "memory/c/memory.usage_in_bytes" => Some("2000".into()),
                _ => None,
            }
        };
        assert_eq!(cgroups_headroom("0::/a/b\n", files), Some(4000));
        assert_eq!(cgroups_headroom("4:memory:/c\n0::/x\n", files), Some(7000));
        assert_eq!(cgroups_headroom("3:cpu:/a\n", files), None);
        assert_eq!(cgroups_headroom("garbage", files), None);
    }

    #[test]
    fn a_refused_allocation_is_an_error_naming_the_argument() {
        match zeros("trials", usize::MAX / 8) {
            Err(Error::Invalid {
                what: "trials",
                reason,
            }) => {
                assert!(reason.contains("allocator"), "{reason}")
            }
            other => panic!("{:?}", other.map(|v| v.len())),
        }
        assert_eq!(zeros("trials", 3).ok(), Some(vec![0.0; 3]));
    }
}
