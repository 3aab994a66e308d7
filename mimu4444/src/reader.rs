//! The MIMU4444 binary log: 106-byte packets, big-endian (`mimu4444/README.md`).
//!
//! | bytes | content |
//! |---|---|
//! | 0 | `0xAA` (header) |
//! | 1–2 | packet counter, u16 (wraps) |
//! | 3 | `0x64` |
//! | 4–7 | timestamp, u32 ticks of a 64 MHz clock (wraps) |
//! | 8–103 | 8 chips × (ax, ay, az, gx, gy, gz), i16 each, in the chip's own axes |
//! | 104–105 | checksum: the sum of bytes 0–103 modulo 2¹⁶ |
//!
//! [`scan`] finds the packets: a packet starts at a `0xAA` whose byte 3 is `0x64` and whose
//! checksum holds; anything else is skipped one byte at a time (and counted) until the next
//! such start, so junk before, between or after packets and a corrupted packet cost only
//! themselves. A counter that does not advance by one is reported as a gap. [`Samples`]
//! converts the packets to SI units: time from the unwrapped timestamps (s, from the first
//! packet), accelerations (m/s²) and rates (rad/s).

use leverarm::calibration::STANDARD_GRAVITY;

/// Bytes per packet.
pub const PACKET_LEN: usize = 106;
/// The first byte of a packet.
pub const HEADER: u8 = 0xAA;
/// Byte 3 of a packet.
pub const MARKER: u8 = 0x64;
/// Chips per packet.
pub const CHIPS: usize = 8;
/// Ticks per second of the timestamp's clock.
pub const CLOCK_HZ: f64 = 64e6;
/// Accelerometer counts per g (±16 g range).
pub const ACCEL_LSB_PER_G: f64 = 2048.0;
/// Gyro counts per °/s (±2000 °/s range).
pub const GYRO_LSB_PER_DEG_S: f64 = 16.4;
/// The magnitude of a full-scale reading in counts (an i16 reads −32768 to 32767).
pub const FULL_SCALE_LSB: f64 = 32768.0;

/// One packet: its counter, timestamp and the raw readings of every chip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    /// Packet counter (bytes 1–2).
    pub counter: u16,
    /// Timestamp, ticks of [`CLOCK_HZ`] (bytes 4–7).
    pub timestamp: u32,
    /// Per chip `(ax, ay, az, gx, gy, gz)` in counts, in the chip's own axes.
    pub raw: [[i16; 6]; CHIPS],
}

/// A jump of the packet counter: the packet at `index` carries `got` where `expected`
/// (the previous counter plus one, modulo 2¹⁶) was due.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CounterGap {
    /// Index of the packet after the gap.
    pub index: usize,
    /// The counter due.
    pub expected: u16,
    /// The counter read.
    pub got: u16,
}

impl CounterGap {
    /// Packets missing in the gap (modulo 2¹⁶: a repeated counter counts 65 535).
    pub fn missing(&self) -> u16 {
        self.got.wrapping_sub(self.expected)
    }
}

/// The packets of a byte stream and what was not a packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scan {
    /// The packets, in stream order.
    pub packets: Vec<Packet>,
    /// Bytes skipped before and between packets (junk, corrupted packets).
    pub skipped: usize,
    /// Bytes after the last packet too few to hold one (a truncated last packet).
    pub trailing: usize,
    /// Where the counter jumped.
    pub gaps: Vec<CounterGap>,
}

fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_be_bytes([b[i], b[i + 1]])
}

/// The sum of bytes 0–103 modulo 2¹⁶ (the checksum of a packet).
pub fn checksum(packet: &[u8]) -> u16 {
    packet[..PACKET_LEN - 2]
        .iter()
        .fold(0u16, |s, &b| s.wrapping_add(u16::from(b)))
}

/// The packet at the start of `b`, if one is there (header, marker, checksum).
fn packet_at(b: &[u8]) -> Option<Packet> {
    let p = b.get(..PACKET_LEN)?;
    if p[0] != HEADER || p[3] != MARKER || checksum(p) != u16_at(p, PACKET_LEN - 2) {
        return None;
    }
    let mut raw = [[0i16; 6]; CHIPS];
    for (c, chip) in raw.iter_mut().enumerate() {
        for (k, v) in chip.iter_mut().enumerate() {
            let i = 8 + 12 * c + 2 * k;
            *v = i16::from_be_bytes([p[i], p[i + 1]]);
        }
    }
    Some(Packet {
        counter: u16_at(p, 1),
        timestamp: u32::from_be_bytes([p[4], p[5], p[6], p[7]]),
        raw,
    })
}

/// Find every packet of `bytes`, resynchronising after anything that is not one.
pub fn scan(bytes: &[u8]) -> Scan {
    let mut packets: Vec<Packet> = Vec::with_capacity(bytes.len() / PACKET_LEN);
    let mut gaps = Vec::new();
    let (mut i, mut skipped) = (0, 0);
    while i + PACKET_LEN <= bytes.len() {
        match packet_at(&bytes[i..]) {
            Some(p) => {
                if let Some(prev) = packets.last() {
                    let expected = prev.counter.wrapping_add(1);
                    if p.counter != expected {
                        gaps.push(CounterGap {
                            index: packets.len(),
                            expected,
                            got: p.counter,
                        });
                    }
                }
                packets.push(p);
                i += PACKET_LEN;
            }
            None => {
                i += 1;
                skipped += 1;
            }
        }
    }
    Scan {
        packets,
        skipped,
        trailing: bytes.len() - i,
        gaps,
    }
}

/// The readings of a log in SI units, sample after sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    /// Time of each sample (s) from the first, from the unwrapped timestamps.
    pub time: Vec<f64>,
    /// 24 accelerations per sample (m/s²): chip 1 x, y, z, chip 2 x, y, z, … (chip axes).
    pub accel: Vec<f64>,
    /// 24 rates per sample (rad/s): chip 1 x, y, z, … (chip axes).
    pub gyro: Vec<f64>,
}

/// m/s² per accelerometer count.
pub fn accel_per_lsb() -> f64 {
    STANDARD_GRAVITY / ACCEL_LSB_PER_G
}

/// rad/s per gyro count.
pub fn gyro_per_lsb() -> f64 {
    (1.0 / GYRO_LSB_PER_DEG_S).to_radians()
}

impl Samples {
    /// The samples of `packets`: every timestamp difference taken modulo 2³² (the clock
    /// wraps), so the time keeps increasing across a wrap.
    pub fn of(packets: &[Packet]) -> Self {
        let n = packets.len();
        let (mut time, mut accel, mut gyro) = (
            Vec::with_capacity(n),
            Vec::with_capacity(24 * n),
            Vec::with_capacity(24 * n),
        );
        let mut ticks = 0u64;
        let (a, g) = (accel_per_lsb(), gyro_per_lsb());
        for (k, p) in packets.iter().enumerate() {
            if k > 0 {
                ticks += u64::from(p.timestamp.wrapping_sub(packets[k - 1].timestamp));
            }
            time.push(ticks as f64 / CLOCK_HZ);
            for chip in &p.raw {
                accel.extend(chip[..3].iter().map(|&v| f64::from(v) * a));
                gyro.extend(chip[3..].iter().map(|&v| f64::from(v) * g));
            }
        }
        Self { time, accel, gyro }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

#[cfg(test)]
mod tests;
