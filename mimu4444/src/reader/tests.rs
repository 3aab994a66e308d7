//! The reader on bytes built here, one field at a time, against the format's table.

use super::*;

/// A packet's bytes: header, counter, marker, timestamp, readings, checksum (summed here in
/// u32 and reduced, not with the reader's fold).
fn packet(counter: u16, timestamp: u32, raw: &[[i16; 6]; CHIPS]) -> Vec<u8> {
    let mut b = vec![0xAA, (counter >> 8) as u8, (counter & 0xff) as u8, 0x64];
    b.extend_from_slice(&timestamp.to_be_bytes());
    for chip in raw {
        for v in chip {
            b.extend_from_slice(&v.to_be_bytes());
        }
    }
    let sum: u32 = b.iter().map(|&x| u32::from(x)).sum();
    b.extend_from_slice(&((sum & 0xffff) as u16).to_be_bytes());
    assert_eq!(b.len(), 106);
    b
}

fn readings(seed: i16) -> [[i16; 6]; CHIPS] {
    core::array::from_fn(|c| {
        core::array::from_fn(|k| {
            seed.wrapping_mul(31)
                .wrapping_add(((c * 6 + k) as i16).wrapping_mul(997))
        })
    })
}

const PERIOD: u32 = 1_024_000;

#[test]
fn valid_packets_are_read_field_by_field() {
    let mut bytes = Vec::new();
    for k in 0..3u16 {
        bytes.extend(packet(
            300 + k,
            5_000 + u32::from(k) * PERIOD,
            &readings(k as i16),
        ));
    }
    let s = scan(&bytes);
    assert_eq!((s.packets.len(), s.skipped, s.trailing), (3, 0, 0));
    assert!(s.gaps.is_empty());
    assert_eq!(s.packets[1].counter, 301);
    assert_eq!(s.packets[2].timestamp, 5_000 + 2 * PERIOD);
    assert_eq!(s.packets[2].raw, readings(2));
}

#[test]
fn the_counter_high_byte_carries() {
    // byte 2 wraps from 0xff to 0x00 while byte 1 goes from 0x19 to 0x1a: no gap
    let bytes: Vec<u8> = [0x19ff, 0x1a00]
        .iter()
        .enumerate()
        .flat_map(|(k, &c)| packet(c, k as u32 * PERIOD, &readings(0)))
        .collect();
    assert_eq!(bytes[1..3], [0x19, 0xff]);
    let s = scan(&bytes);
    assert_eq!(s.packets.len(), 2);
    assert!(s.gaps.is_empty(), "{:?}", s.gaps);
    // and the counter wraps at 2^16
    let bytes: Vec<u8> = [0xffff, 0x0000]
        .iter()
        .flat_map(|&c| packet(c, 0, &readings(0)))
        .collect();
    assert!(scan(&bytes).gaps.is_empty());
}

#[test]
fn a_counter_gap_is_reported() {
    let mut bytes = packet(10, 0, &readings(0));
    bytes.extend(packet(11, PERIOD, &readings(1)));
    bytes.extend(packet(14, 4 * PERIOD, &readings(2)));
    let s = scan(&bytes);
    assert_eq!(s.packets.len(), 3);
    assert_eq!(
        s.gaps,
        vec![CounterGap {
            index: 2,
            expected: 12,
            got: 14
        }]
    );
    assert_eq!(s.gaps[0].missing(), 2);
    // the time follows the timestamps, not the counter
    assert_eq!(Samples::of(&s.packets).time[2], 4.0 * 0.016);
}

#[test]
fn junk_before_and_between_packets_is_skipped_and_counted() {
    // four bytes of junk (one of them a false header), a packet, seven bytes, a packet
    let mut bytes = vec![0x00, 0xAA, 0x12, 0x34];
    bytes.extend(packet(1, 0, &readings(0)));
    bytes.extend([0xAA, 0x19, 0x02, 0x64, 0x00, 0x01, 0x02]);
    bytes.extend(packet(2, PERIOD, &readings(1)));
    let s = scan(&bytes);
    assert_eq!(s.packets.len(), 2);
    assert_eq!((s.skipped, s.trailing), (11, 0));
    assert_eq!(s.packets[1].raw, readings(1));
}

#[test]
fn a_bad_checksum_costs_only_its_packet() {
    let mut bytes = packet(1, 0, &readings(0));
    let mut bad = packet(2, PERIOD, &readings(1));
    bad[50] ^= 0x01;
    bytes.extend(&bad);
    bytes.extend(packet(3, 2 * PERIOD, &readings(2)));
    let s = scan(&bytes);
    assert_eq!(s.packets.len(), 2);
    assert_eq!(s.skipped, 106);
    assert_eq!(s.packets[1].counter, 3);
    assert_eq!(s.gaps.len(), 1);
    // a checksum byte itself corrupted: the same
    let mut bytes = packet(1, 0, &readings(0));
    bytes[105] ^= 0x80;
    assert!(scan(&bytes).packets.is_empty());
    // a wrong marker with a consistent checksum is not a packet either
    let mut p = packet(1, 0, &readings(0));
    p[3] = 0x65;
    let sum: u32 = p[..104].iter().map(|&x| u32::from(x)).sum();
    p[104..].copy_from_slice(&((sum & 0xffff) as u16).to_be_bytes());
    assert!(scan(&p).packets.is_empty());
}

#[test]
fn a_truncated_last_packet_is_trailing() {
    let mut bytes = packet(1, 0, &readings(0));
    bytes.extend(&packet(2, PERIOD, &readings(1))[..83]);
    let s = scan(&bytes);
    assert_eq!((s.packets.len(), s.skipped, s.trailing), (1, 0, 83));
    assert!(scan(&[]).packets.is_empty());
}

#[test]
fn time_is_unwrapped_across_the_clock_wrap() {
    let start = u32::MAX - 1_000_000;
    let bytes: Vec<u8> = (0..3u32)
        .flat_map(|k| {
            packet(
                k as u16,
                start.wrapping_add(k * PERIOD),
                &readings(k as i16),
            )
        })
        .collect();
    let s = scan(&bytes);
    assert!(
        s.packets[1].timestamp < s.packets[0].timestamp,
        "the clock wrapped"
    );
    let t = Samples::of(&s.packets).time;
    assert_eq!(t, vec![0.0, 0.016, 0.032]);
}

#[test]
fn readings_are_converted_to_si_in_the_chips_axes() {
    let mut raw = [[0i16; 6]; CHIPS];
    raw[0] = [2048, -2048, 1024, 164, -164, 0];
    raw[7] = [0, 0, -32768, 0, 0, 32767];
    let s = Samples::of(&scan(&packet(0, 7, &raw)).packets);
    assert_eq!(s.len(), 1);
    let g = 9.806_65;
    assert_eq!(s.accel[..3], [g, -g, g / 2.0]);
    let ten_deg = 10.0_f64.to_radians();
    assert!((s.gyro[0] - ten_deg).abs() < 1e-15 && (s.gyro[1] + ten_deg).abs() < 1e-15);
    assert_eq!(s.accel[23], -16.0 * g);
    // 32767 counts: 1998 °/s
    assert!((s.gyro[23] - (32767.0 / 16.4_f64).to_radians()).abs() < 1e-12);
    assert_eq!(s.time, vec![0.0]);
}
