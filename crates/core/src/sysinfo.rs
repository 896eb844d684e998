//! What the machine has to give: memory available now (for refusing photon
//! budgets that cannot fit before any work starts).

/// Bytes of memory available now (Linux `/proc/meminfo`'s `MemAvailable`);
/// `None` where the system does not say.
pub fn memory_available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
