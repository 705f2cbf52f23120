//! Peak resident memory of this process: `VmHWM` in `/proc/self/status` (Linux), the high-water
//! mark of the resident set since the process started.

/// Peak resident set size in bytes, or `None` where `/proc/self/status` has no `VmHWM`.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    #[test]
    fn peak_rss_is_positive_on_linux() {
        assert!(super::peak_rss_bytes().is_some_and(|b| b > 0));
    }
}
