//! What the benches measure with: CPU seconds and peak memory of this process, from /proc,
//! and a median-of-runs timer over them.

use std::time::Instant;

/// CPU seconds (user + system) of this process so far.
pub(crate) fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = after
        .split_whitespace()
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    // utime and stime are fields 14 and 15, i.e. 11 and 12 after the command name; 100 ticks/s.
    (f.get(11).unwrap_or(&0.0) + f.get(12).unwrap_or(&0.0)) / 100.0
}

/// Peak resident memory of this process so far, in MB.
#[allow(dead_code, reason = "not every bench reports memory")]
pub(crate) fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Runs `f` `runs` times and prints the median wall and CPU seconds.
#[allow(dead_code, reason = "not every bench uses it")]
pub(crate) fn bench<T>(label: &str, runs: usize, mut f: impl FnMut() -> T) {
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    for _ in 0..runs {
        let (w, c) = (Instant::now(), cpu_seconds());
        std::hint::black_box(f());
        walls.push(w.elapsed().as_secs_f64());
        cpus.push(cpu_seconds() - c);
    }
    walls.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!(
            "{label:<34} median {:>7.3} s wall {:>7.3} s CPU  (peak RSS so far {:.0} MB)",
            walls[runs / 2],
            cpus[runs / 2],
            peak_rss_mb()
        );
    }
}
