//! How much memory a run may use for its record, and fallible reservation.
//!
//! A record is reserved once, before the first step, so a run that would not fit is refused
//! before it starts rather than aborting the process part-way. The limit is, by default, the
//! smaller of [`MAX_RECORD_BYTES`] (16 GB) and half of what the process may use: the address-space
//! limit (`ulimit -v`, `RLIMIT_AS`), the cgroup limit (`memory.max`) and the memory the kernel
//! reports available (`MemAvailable`). The environment variable `NHWMM_RECORD_LIMIT` (bytes)
//! replaces that default; a scenario's `record_limit` key replaces both for one run.

use crate::error::{Error, Result};

/// The largest record allowed by default, bytes.
pub const MAX_RECORD_BYTES: u64 = 16_000_000_000;

/// The environment variable that replaces the default record limit (bytes).
pub const RECORD_LIMIT_ENV: &str = "NHWMM_RECORD_LIMIT";

/// Reads the first number (in `unit` bytes) that follows `key` on a line of `text`.
fn field(text: &str, key: &str, unit: u64) -> Option<u64> {
    text.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l[key.len()..].split_whitespace().next())
        .and_then(|v| v.parse::<u64>().ok())
        .map(|v| v.saturating_mul(unit))
}

/// What this process may use, bytes: the least of `RLIMIT_AS`, the cgroup limit and
/// `MemAvailable` (`None` where none is known, e.g. off Linux).
pub fn available_bytes() -> Option<u64> {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let rlimit = read("/proc/self/limits").and_then(|t| field(&t, "Max address space", 1));
    let cgroup = read("/sys/fs/cgroup/memory.max")
        .or_else(|| read("/sys/fs/cgroup/memory/memory.limit_in_bytes"))
        .and_then(|t| t.trim().parse::<u64>().ok());
    let avail = read("/proc/meminfo").and_then(|t| field(&t, "MemAvailable:", 1024));
    [rlimit, cgroup, avail].into_iter().flatten().min()
}

/// The record limit used when a run sets none: `NHWMM_RECORD_LIMIT` if set (an invalid value is
/// an error naming it), else min(16 GB, half of [`available_bytes`]).
pub fn default_record_limit() -> Result<u64> {
    if let Ok(v) = std::env::var(RECORD_LIMIT_ENV) {
        return match v.trim().parse::<f64>() {
            Ok(x) if (1.0..1.8e19).contains(&x) && x.fract() == 0.0 => Ok(x as u64),
            _ => Err(Error::Config {
                key: RECORD_LIMIT_ENV.into(),
                message: format!("expected an integer number of bytes >= 1, got `{v}`"),
            }),
        };
    }
    Ok(available_bytes().map_or(MAX_RECORD_BYTES, |a| (a / 2).min(MAX_RECORD_BYTES)))
}

/// Refuses `bytes` above `limit`, naming `what` and the `remedy`.
pub fn check(what: &str, bytes: u64, limit: u64, remedy: &str) -> Result<()> {
    if bytes > limit {
        return Err(Error::OutOfMemory {
            what: what.into(),
            bytes,
            limit,
            remedy: remedy.into(),
        });
    }
    Ok(())
}

/// `Vec::try_reserve_exact` with the failure as [`Error::OutOfMemory`].
pub fn try_reserve(v: &mut Vec<f64>, n: usize, what: &str, remedy: &str) -> Result<()> {
    v.try_reserve_exact(n).map_err(|_| Error::OutOfMemory {
        what: what.into(),
        bytes: (n as u64).saturating_mul(8),
        limit: 0,
        remedy: remedy.into(),
    })
}

/// Page-table population of reserved but untouched memory (Linux: `madvise(MADV_POPULATE_WRITE)`,
/// kernel 5.14+; elsewhere, or where the kernel refuses, nothing happens).
#[cfg(target_os = "linux")]
mod populate {
    const MADV_POPULATE_WRITE: i32 = 23;
    const PAGE: usize = 4096;

    unsafe extern "C" {
        fn madvise(addr: *mut core::ffi::c_void, len: usize, advice: i32) -> i32;
    }

    /// Faults in, writable, the pages of `[addr, addr + len)` without changing their contents.
    pub fn range(addr: usize, len: usize) {
        if len == 0 {
            return;
        }
        let start = addr & !(PAGE - 1);
        // SAFETY: MADV_POPULATE_WRITE populates page tables as write faults would; it neither
        // reads nor changes memory contents (so it cannot race with the owner's writes), and a
        // range not mapped (any more) is an error (ENOMEM), not undefined behaviour.
        unsafe {
            madvise(start as *mut _, addr + len - start, MADV_POPULATE_WRITE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod populate {
    pub fn range(_addr: usize, _len: usize) {}
}

/// Reserved bytes below which [`Prefault::start`] does nothing (a thread costs tens of us;
/// 1 MB is 256 page faults, about as long).
pub const PREFAULT_MIN_BYTES: usize = 1 << 20;

/// Rounds in which [`Prefault`] walks its ranges: round k faults in the k-th sixteenth of every
/// range, in the order a columnar record first writes them.
const PREFAULT_ROUNDS: usize = 16;

/// The spare capacity of `v` (reserved, not yet written) as an address range, bytes.
pub fn spare_range(v: &mut Vec<f64>) -> (usize, usize) {
    let spare = v.spare_capacity_mut();
    (spare.as_mut_ptr() as usize, std::mem::size_of_val(spare))
}

/// A second thread that faults in the pages of a freshly reserved record while the run fills it,
/// so the first-touch page faults (and the kernel's zeroing of 4 KB per page) leave the stepping
/// thread. It changes no memory contents: what is recorded is the same with or without it. Its
/// drop waits for the thread (it has finished long before in any run it pays for).
#[derive(Debug, Default)]
pub struct Prefault(Option<std::thread::JoinHandle<()>>);

impl Prefault {
    /// Starts faulting in `ranges` (from [`spare_range`]) if they add up to
    /// [`PREFAULT_MIN_BYTES`] or more; nothing if the thread cannot be spawned.
    pub fn start(ranges: Vec<(usize, usize)>) -> Self {
        let total: usize = ranges.iter().map(|r| r.1).sum();
        if total < PREFAULT_MIN_BYTES || cfg!(not(target_os = "linux")) {
            return Prefault(None);
        }
        let walk = move || {
            for k in 0..PREFAULT_ROUNDS {
                for &(a, n) in &ranges {
                    let (lo, hi) = (n * k / PREFAULT_ROUNDS, n * (k + 1) / PREFAULT_ROUNDS);
                    populate::range(a + lo, hi - lo);
                }
            }
        };
        let thread = std::thread::Builder::new()
            .name("nhwmm-prefault".into())
            .spawn(walk);
        Prefault(thread.ok())
    }
}

impl Drop for Prefault {
    fn drop(&mut self) {
        if let Some(t) = self.0.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_file_fields_are_read() {
        let t = "Limit Soft Hard Units\nMax address space 2048000000 unlimited bytes\n";
        assert_eq!(field(t, "Max address space", 1), Some(2_048_000_000));
        let t = "Max address space unlimited unlimited bytes\n";
        assert_eq!(field(t, "Max address space", 1), None);
        assert_eq!(
            field("MemAvailable:   1000 kB\n", "MemAvailable:", 1024),
            Some(1_024_000)
        );
    }

    #[test]
    fn default_limit_is_at_most_16_gb_and_positive() {
        let l = default_record_limit().unwrap();
        assert!(l > 0 && l <= MAX_RECORD_BYTES, "{l}");
    }

    #[test]
    fn refusals_name_size_and_remedy() {
        let e = check(
            "the record",
            3_000_000_000,
            1_000_000_000,
            "raise record_every",
        )
        .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("3.00 GB") && m.contains("1.00 GB") && m.contains("record_every"),
            "{m}"
        );
        let mut v: Vec<f64> = Vec::new();
        assert!(matches!(
            try_reserve(&mut v, usize::MAX / 16, "x", "y"),
            Err(Error::OutOfMemory { .. })
        ));
    }
}
