//! Golden hashes: case I, case II and the default single-agent run give bitwise the arrays they
//! gave when `tests/golden_hashes.txt` was written (on the scalar path, on the development
//! machine: x86_64, the Rust toolchain of `rust-toolchain` or the one CI has).
//!
//! A refactor must leave these hashes unchanged. A commit that changes the numbers on purpose
//! regenerates the file in the same commit and says why:
//!
//! ```text
//! NHWMM_BLESS=1 cargo test --release -p nhwmm_core --test golden
//! ```
//!
//! Each line is `run signal hash samples`: the FNV-1a 64 hash of the signal's f64 bit patterns.
//! A mismatch names the run and the first signal that differs.

use nhwmm_core::lanes::KernelChoice;
use nhwmm_core::record::Record;
use nhwmm_core::scenario::Scenario;
use nhwmm_core::sim::{simulate, simulate_single, SingleScenario};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn fnv1a(data: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in data {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

fn lines(run: &str, rec: &Record) -> Vec<String> {
    rec.signals
        .iter()
        .map(|s| format!("{run} {} {:016x} {}", s.name, fnv1a(&s.data), s.len()))
        .collect()
}

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden_hashes.txt")
}

fn current() -> Vec<String> {
    let mut out = Vec::new();
    for (name, mut s) in [
        ("case1", Scenario::paper_case1()),
        ("case2", Scenario::paper_case2()),
    ] {
        s.run.kernel = KernelChoice::Scalar;
        let o = simulate(&s).expect("the paper's case runs");
        assert!(o.error.is_none(), "{name} stopped early: {:?}", o.error);
        out.extend(lines(name, &o.record));
    }
    let o = simulate_single(&SingleScenario::default()).expect("the single-agent run runs");
    assert!(o.error.is_none(), "single stopped early: {:?}", o.error);
    out.extend(lines("single", &o.record));
    out
}

#[test]
fn case1_case2_and_single_agent_runs_match_their_golden_hashes() {
    let now = current();
    if std::env::var_os("NHWMM_BLESS").is_some() {
        std::fs::write(golden_path(), now.join("\n") + "\n").expect("write golden hashes");
        return;
    }
    let text = std::fs::read_to_string(golden_path()).expect("tests/golden_hashes.txt exists");
    let key = |l: &str| {
        let mut it = l.split_whitespace();
        (
            format!("{} {}", it.next().unwrap_or(""), it.next().unwrap_or("")),
            l.to_string(),
        )
    };
    let stored: BTreeMap<String, String> = text.lines().map(key).collect();
    let fresh: BTreeMap<String, String> = now.iter().map(|l| key(l)).collect();
    let missing: Vec<_> = stored.keys().filter(|k| !fresh.contains_key(*k)).collect();
    assert!(
        missing.is_empty(),
        "signals no longer recorded: {missing:?}"
    );
    // every stored signal must be bitwise identical; new signals are allowed only with a bless
    let mut differ = Vec::new();
    for (k, line) in &fresh {
        match stored.get(k) {
            Some(s) if s == line => {}
            Some(s) => differ.push(format!("{k}: stored `{s}`, now `{line}`")),
            None => differ.push(format!(
                "{k}: not in the golden file (new signal: bless it)"
            )),
        }
    }
    assert!(
        differ.is_empty(),
        "{} signals differ from tests/golden_hashes.txt:\n{}",
        differ.len(),
        differ.join("\n")
    );
    assert!(
        stored.len() >= 30,
        "golden file too small: {} lines",
        stored.len()
    );
}
