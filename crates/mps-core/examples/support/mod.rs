//! Machine-load readings shared by the timing examples (Linux `/proc`), so a
//! timed run can report how much CPU other processes took meanwhile.

use std::time::Duration;

/// User + system CPU time of this process (every thread), from
/// `/proc/self/stat` (Linux; clock ticks taken as 100 Hz), or None.
pub fn process_cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let (utime, stime): (u64, u64) = (f.get(11)?.parse().ok()?, f.get(12)?.parse().ok()?);
    Some(Duration::from_millis(10 * (utime + stime)))
}

/// Busy (non-idle, non-iowait) CPU time of the whole machine, from the
/// first line of `/proc/stat` (Linux; 100 Hz ticks), or None.
pub fn machine_busy_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let f: Vec<u64> = stat
        .lines()
        .next()?
        .split_whitespace()
        .skip(1)
        .take(8)
        .map(|v| v.parse().ok())
        .collect::<Option<_>>()?;
    // user nice system idle iowait irq softirq steal
    let busy = f[0] + f[1] + f[2] + f[5] + f[6] + f[7];
    Some(Duration::from_millis(10 * busy))
}

/// FNV-1a hash of the bits of every position, velocity and pressure: two
/// runs with the same hash computed the same state, bit for bit (used to
/// show that a speed-up changed no result).
#[allow(dead_code)] // Not every example prints it.
pub fn state_hash(p: &mps_core::Particles) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let words = p.pos.iter().chain(&p.vel).flat_map(|v| [v.x, v.y]);
    for w in words.chain(p.pressure.iter().copied()) {
        for b in w.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}
