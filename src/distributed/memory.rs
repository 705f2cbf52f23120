//! Peak resident memory of this process: `VmHWM` in `/proc/self/status` (Linux), the high-water
//! mark of the resident set since the process started.

/// Peak resident set size in bytes, or `None` where `/proc/self/status` has no `VmHWM`.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// CPU seconds (user + system, all threads) this process has used, or `None` where /proc has
/// neither source. Unlike wall time it does not grow when other jobs share the cores. From the
/// scheduler's run time of each live thread (nanosecond resolution, [`scheduler_cpu_seconds`])
/// where the kernel shows it, else from `/proc/self/stat` (10 ms ticks: too coarse for the
/// planner's 20 ms FE runs).
pub fn cpu_seconds() -> Option<f64> {
    scheduler_cpu_seconds().or_else(tick_cpu_seconds)
}

/// The sum over the process's live threads of `se.sum_exec_runtime` (milliseconds, to the
/// nanosecond) in `/proc/self/task/*/sched` (kernels built with CONFIG_SCHED_DEBUG); threads
/// that have exited are not counted. None where the main thread has no such file.
pub fn scheduler_cpu_seconds() -> Option<f64> {
    let runtime = |path: std::path::PathBuf| -> Option<f64> {
        let text = std::fs::read_to_string(path).ok()?;
        let line = text
            .lines()
            .find(|l| l.starts_with("se.sum_exec_runtime"))?;
        line.split(':').nth(1)?.trim().parse::<f64>().ok()
    };
    // The main thread first: without it the source is unavailable (not a race with an exit).
    let mut total = runtime(std::path::PathBuf::from("/proc/self/sched"))?;
    let main = std::process::id().to_string();
    for entry in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        if entry.file_name().to_string_lossy() == main {
            continue;
        }
        // A thread that exits meanwhile is skipped.
        total += runtime(entry.path().join("sched")).unwrap_or(0.0);
    }
    Some(total / 1e3)
}

/// CPU seconds from `/proc/self/stat` (USER_HZ = 100 ticks a second on Linux).
fn tick_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may contain spaces) in parentheses: state is the 3rd
    // field, utime the 14th, stime the 15th.
    let rest = &stat[stat.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn peak_rss_is_positive_on_linux() {
        assert!(super::peak_rss_bytes().is_some_and(|b| b > 0));
    }

    #[test]
    fn cpu_seconds_grow_with_work() {
        let a = super::cpu_seconds().expect("/proc/self/stat on Linux");
        let mut x = 0.0f64;
        let t = std::time::Instant::now();
        while t.elapsed().as_secs_f64() < 0.3 {
            x += x.sin() + 1.0;
        }
        let b = super::cpu_seconds().unwrap();
        assert!(x > 0.0 && b > a, "{a} -> {b}");
    }
}
