//! Capture round trips, importers and bad input, on traffic built with the protocol crate.

use super::frames::{decode, periods};
use super::import::{detect, import, Format};
use super::*;
use brail_protocol::packet::{encode_status, SyncWrite};
use brail_protocol::{encode_instruction, Instruction, StatusError};

/// (position, speed, load) register values each of the six servos replied in one period.
type PeriodValues = [(u16, u16, u16); 6];

/// `n` periods of BRAIL traffic at 1 Mbps: six READs of 36..41 with replies, then one
/// SYNC_WRITE of Moving Speed. Returns the capture and the values the replies carried.
fn traffic(n: usize) -> (Capture, Vec<PeriodValues>) {
    let mut c = Capture::default();
    let mut values = Vec::new();
    let mut buf = [0u8; 64];
    for k in 0..n {
        let mut t = 0.01 * k as f64;
        let mut row = [(0, 0, 0); 6];
        for id in 1..=6u8 {
            let read = Instruction::Read {
                address: 36,
                length: 6,
            };
            let len = encode_instruction(id, &read, &mut buf).unwrap();
            c.runs.push(ByteRun {
                t,
                direction: Direction::Tx,
                bytes: buf[..len].to_vec(),
                end: t,
            });
            t += 100e-6;
            let v = (500 + k as u16 + id as u16, 1024 + id as u16, 30 * id as u16);
            row[id as usize - 1] = v;
            let mut p = Vec::new();
            for w in [v.0, v.1, v.2] {
                p.extend_from_slice(&w.to_le_bytes());
            }
            let len = encode_status(id, StatusError::NONE, &p, &mut buf).unwrap();
            c.runs.push(ByteRun {
                t,
                direction: Direction::Rx,
                bytes: buf[..len].to_vec(),
                end: t,
            });
            t += 130e-6;
        }
        let mut data = Vec::new();
        for id in 1..=6u8 {
            data.push(id);
            data.extend_from_slice(&(100 * id as u16 + k as u16).to_le_bytes());
        }
        let sw = Instruction::SyncWrite(SyncWrite::new(32, 2, &data).unwrap());
        let len = encode_instruction(0xFE, &sw, &mut buf).unwrap();
        c.runs.push(ByteRun {
            t,
            direction: Direction::Tx,
            bytes: buf[..len].to_vec(),
            end: t,
        });
        values.push(row);
    }
    (c, values)
}

fn single_channel(c: &Capture) -> Capture {
    let mut out = c.clone();
    for r in &mut out.runs {
        r.direction = Direction::Unknown;
    }
    out
}

fn check_periods(decoded: &frames::Decoded, values: &[PeriodValues]) {
    let ps = periods(decoded);
    assert_eq!(ps.len(), values.len());
    for (k, (p, v)) in ps.iter().zip(values).enumerate() {
        assert_eq!(p.feedback.len(), 6, "period {k}");
        for (id, fb) in &p.feedback {
            let want = v[*id as usize - 1];
            assert_eq!(
                (fb.present_position, fb.present_speed, fb.present_load),
                want
            );
        }
        assert_eq!(p.commands.len(), 6);
        assert_eq!(p.commands[2], (3, 300 + k as u16));
    }
}

#[test]
fn text_round_trip_recovers_every_packet_and_period() {
    let (c, values) = traffic(20);
    let back = text::read(&text::write(&c, "brail capture v1\n1000000 bit/s")).unwrap();
    assert_eq!(back.runs.len(), c.runs.len());
    for (a, b) in back.runs.iter().zip(&c.runs) {
        assert_eq!((a.direction, &a.bytes), (b.direction, &b.bytes));
        assert!((a.t - b.t).abs() < 1e-6);
    }
    let d = decode(&back);
    assert_eq!(d.packets.len(), 20 * 13);
    assert!(d.issues.is_empty(), "{:?}", d.issues);
    check_periods(&d, &values);
}

#[test]
fn binary_round_trip_is_exact() {
    let (c, _) = traffic(5);
    let back = binary::read(&binary::write(&c)).unwrap();
    assert_eq!(back.runs, c.runs);
    assert!(back.warnings.is_empty());
}

#[test]
fn direction_is_inferred_on_single_channel_captures() {
    let (c, values) = traffic(10);
    let d = decode(&single_channel(&c));
    assert!(d.issues.is_empty(), "{:?}", d.issues);
    let rx = d.packets.iter().filter(|p| !p.is_instruction()).count();
    assert_eq!(rx, 60);
    check_periods(&d, &values);
}

#[test]
fn noise_checksum_errors_and_timeouts_are_reported_with_times() {
    let (mut c, _) = traffic(3);
    // Corrupt the reply of ID 2 in period 1 and drop the reply of ID 5 in period 2; add line
    // noise before period 0.
    c.runs[16].bytes[6] ^= 0x10;
    c.runs.remove(13 + 13 + 9);
    c.runs.insert(
        0,
        ByteRun {
            t: 0.0,
            direction: Direction::Rx,
            bytes: vec![0x13, 0xFF, 0x37],
            end: 0.0,
        },
    );
    let d = decode(&c);
    assert_eq!(d.count("checksum"), 1, "{:?}", d.issues);
    assert_eq!(d.count("timeout"), 2, "{:?}", d.issues);
    let ps = periods(&d);
    assert_eq!(ps.len(), 3);
    assert_eq!(ps[1].feedback.len(), 5);
    assert_eq!(ps[2].feedback.len(), 5);
    let timeout = d
        .issues
        .iter()
        .find(|i| i.kind == "timeout" && i.t > 0.02)
        .unwrap();
    assert!(
        (timeout.t - (0.02 + 4.0 * 230e-6)).abs() < 1e-9,
        "{timeout:?}"
    );
}

/// A reply cut short (its LEN one too high, as noise makes it) ends where the master talks
/// again: it is reported truncated, and the retried READ of ID 1 that follows is paired with
/// its own reply and stays in the period its first READ opened. Kept open, the cut frame
/// would take the retry reply's 0xFF header byte as its checksum, which then checks out.
#[test]
fn a_cut_reply_ends_at_the_next_request_and_its_retry_stays_in_its_period() {
    let (mut c, values) = traffic(2);
    let (read, reply) = (c.runs[13].clone(), c.runs[14].clone());
    c.runs[14].bytes[3] += 1;
    let retry_t = 0.01 + 180e-6;
    for (k, (mut run, dt)) in [(read, 0.0), (reply, 100e-6)].into_iter().enumerate() {
        run.t = retry_t + dt;
        c.runs.insert(15 + k, run);
    }
    let d = decode(&c);
    assert_eq!(d.count("truncated"), 1, "{:?}", d.issues);
    assert_eq!(d.count("checksum"), 0, "{:?}", d.issues);
    let ps = periods(&d);
    assert_eq!(ps.len(), 2);
    assert!((ps[1].t - 0.01).abs() < 1e-12, "{}", ps[1].t);
    let (id, fb) = &ps[1].feedback[0];
    assert_eq!(*id, 1);
    assert_eq!(
        (fb.present_position, fb.present_speed, fb.present_load),
        values[1][0]
    );
    let end = fb.request_end.unwrap();
    assert!((end - (retry_t + 8.0 * BYTE_S)).abs() < 1e-12, "{end}");
    // On one channel the retry's run opens with a header after the line was idle.
    let d = decode(&single_channel(&c));
    assert_eq!(d.count("truncated"), 1, "{:?}", d.issues);
    let ps = periods(&d);
    assert!((ps[1].t - 0.01).abs() < 1e-12, "{}", ps[1].t);
    assert_eq!(ps[1].feedback.len(), 6);
    let fb = &ps[1].feedback[0].1;
    assert_eq!(fb.present_position, values[1][0].0);
}

/// Per-byte times of a capture at 1 Mbps (10 µs per byte).
fn bytes_with_times(c: &Capture) -> Vec<(f64, u8)> {
    c.runs
        .iter()
        .flat_map(|r| {
            r.bytes
                .iter()
                .enumerate()
                .map(move |(i, b)| (r.t + 10e-6 * i as f64, *b))
        })
        .collect()
}

#[test]
fn saleae_logic1_csv_imports() {
    let (c, values) = traffic(4);
    let mut csv = String::from("Time [s],Value,Parity Error,Framing Error\n");
    for (t, b) in bytes_with_times(&c) {
        csv.push_str(&format!("{t:.9},0x{b:02X},,\n"));
    }
    assert_eq!(detect(&csv), Some(Format::Saleae1));
    let imported = import(&csv, Format::Saleae1).unwrap();
    assert!(imported.warnings.is_empty());
    check_periods(&decode(&imported), &values);
}

#[test]
fn saleae_logic2_csv_imports() {
    let (c, values) = traffic(4);
    let mut csv = String::from("name,type,start_time,duration,data\n");
    for (t, b) in bytes_with_times(&c) {
        csv.push_str(&format!(
            "\"Async Serial\",\"data\",{t:.9},8e-06,0x{b:02X}\n"
        ));
    }
    assert_eq!(detect(&csv), Some(Format::Saleae2));
    check_periods(&decode(&import(&csv, Format::Saleae2).unwrap()), &values);
}

#[test]
fn sigrok_annotations_import_with_the_sample_rate() {
    let (c, values) = traffic(4);
    let rate = 24e6;
    let mut ann = String::new();
    for (t, b) in bytes_with_times(&c) {
        let s = (t * rate).round() as u64;
        ann.push_str(&format!("{s}-{} uart-1: {b:02X}\n", s + 216));
    }
    check_periods(
        &decode(&import(&ann, Format::Sigrok { sample_rate: rate }).unwrap()),
        &values,
    );
    assert!(import(&ann, Format::Sigrok { sample_rate: 0.0 }).is_err());
}

#[test]
fn bad_input_gives_errors_with_lines_or_warnings() {
    // Garbage lines: skipped with a warning naming the line; the rest is used.
    let t = "(0.1) TX FFFF0102\nthis is not a capture\n(0.2) TX FFFF0102\n";
    let c = text::read(t).unwrap();
    assert_eq!(c.runs.len(), 2);
    assert!(c.warnings[0].starts_with("line 2:"), "{:?}", c.warnings);
    // A line cut mid-byte (truncated file).
    let c = text::read("(0.1) TX FFFF01020\n(0.2) RX FFFF").unwrap();
    assert_eq!(c.runs.len(), 1);
    assert!(c.warnings[0].contains("line 1") && c.warnings[0].contains("truncated"));
    // Time going backwards is an error at its line.
    let e = text::read("(0.2) TX FF\n(0.1) TX FF\n").unwrap_err();
    assert_eq!(e.line, Some(2));
    // Nothing usable.
    assert!(text::read("").is_err());
    assert!(text::read("hello\nworld\n")
        .unwrap_err()
        .message
        .contains("no byte run"));
    // Binary: wrong magic, truncated record.
    assert!(binary::read(b"NOTACAPTURE").is_err());
    let (c, _) = traffic(2);
    let mut bin = binary::write(&c);
    bin.truncate(bin.len() - 3);
    let partial = binary::read(&bin).unwrap();
    assert_eq!(partial.runs.len(), c.runs.len() - 1);
    assert!(partial.warnings[0].contains("cut short"));
    // A capture at the wrong baud: every byte flagged by the analyser.
    let csv = "Time [s],Value,Parity Error,Framing Error\n0.1,0x12,,Error\n0.2,0x99,,Error\n";
    let e = import(csv, Format::Saleae1).unwrap_err();
    assert!(
        e.message.contains("framing") && e.message.contains("wrong baud"),
        "{e}"
    );
    // Unknown CSV.
    assert_eq!(detect("a,b,c\n1,2,3\n"), None);
}

/// A telemetry record the firmware really produces (one period with nothing read).
fn telemetry_record() -> Vec<u8> {
    use brail_firmware::io::{Command, PeriodInput, ServoReadings};
    let mut fw = brail_firmware::Firmware::new(
        brail_firmware::FirmwareConfig::default(),
        &brail_firmware::model::Params::<f64>::table_i().convert(),
        brail_firmware::gait::Gait::<f64>::table_ii().convert(),
    );
    let out = fw.period(&PeriodInput {
        time_us: 0,
        servos: ServoReadings::default(),
        command: Command::None,
    });
    out.telemetry.to_bytes().to_vec()
}

/// `traffic` with a telemetry record before each SYNC_WRITE, as `brail jump --capture`.
fn traffic_with_telemetry(n: usize) -> Capture {
    let (mut c, _) = traffic(n);
    let rec = telemetry_record();
    let mut runs = Vec::new();
    for r in c.runs.drain(..) {
        if r.direction == Direction::Tx && r.bytes.get(2) == Some(&0xFE) {
            runs.push(ByteRun {
                direction: Direction::Telemetry,
                bytes: rec.clone(),
                ..r.clone()
            });
        }
        runs.push(r);
    }
    c.runs = runs;
    c
}

#[test]
fn telemetry_records_round_trip_and_are_not_bus_traffic() {
    let c = traffic_with_telemetry(4);
    assert_eq!(c.telemetry().count(), 4);
    let text = text::write(&c, "brail capture v2");
    assert!(text.contains(") TM B7"), "{text}");
    let back = text::read(&text).unwrap();
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    assert_eq!(back.telemetry().count(), 4);
    let bin = binary::write(&c);
    assert_eq!(&bin[8..10], &2u16.to_le_bytes());
    assert_eq!(binary::read(&bin).unwrap().runs, c.runs);
    // The decoder sees the same bus with or without the records.
    let (plain, _) = traffic(4);
    let (a, b) = (decode(&c), decode(&plain));
    assert_eq!(a.packets, b.packets);
    assert!(a.issues.is_empty(), "{:?}", a.issues);
}

#[test]
fn version_1_binaries_still_read_and_have_no_telemetry() {
    let (c, _) = traffic(2);
    let mut v1 = binary::write(&c);
    v1[8..10].copy_from_slice(&1u16.to_le_bytes());
    assert_eq!(binary::read(&v1).unwrap().runs, c.runs);
    // Direction 3 did not exist in version 1.
    let mut v1 = binary::write(&traffic_with_telemetry(1));
    v1[8..10].copy_from_slice(&1u16.to_le_bytes());
    let e = binary::read(&v1).unwrap_err();
    assert!(e.message.contains("direction byte 3"), "{e}");
    assert!(binary::read(b"BRAILCAP\x03\x00").is_err());
}

#[test]
fn bad_telemetry_records_are_skipped_with_their_line() {
    let rec = telemetry_record();
    let hex: String = rec.iter().map(|b| format!("{b:02X}")).collect();
    // Cut at a byte boundary, cut mid-byte, one bit flipped (CRC), a good one.
    let mut flipped = rec.clone();
    flipped[20] ^= 1;
    let flipped: String = flipped.iter().map(|b| format!("{b:02X}")).collect();
    let t = format!(
        "(0.1) TM {}\n(0.2) TM {}\n(0.3) TM {flipped}\n(0.4) TM {hex}\n(0.5) TX FFFF\n",
        &hex[..100],
        &hex[..101]
    );
    let c = text::read(&t).unwrap();
    assert_eq!(c.telemetry().count(), 1);
    assert_eq!(c.warnings.len(), 3, "{:?}", c.warnings);
    assert!(c.warnings[0].starts_with("line 1:") && c.warnings[0].contains("50 bytes"));
    assert!(c.warnings[1].starts_with("line 2:") && c.warnings[1].contains("truncated"));
    assert!(c.warnings[2].starts_with("line 3:") && c.warnings[2].contains("Crc"));
    // Binary: a bad record is dropped with its offset, the rest kept.
    let mut cap = traffic_with_telemetry(2);
    cap.runs
        .iter_mut()
        .find(|r| r.direction == Direction::Telemetry)
        .unwrap()
        .bytes
        .truncate(79);
    let back = binary::read(&binary::write(&cap)).unwrap();
    assert_eq!(back.telemetry().count(), 1);
    assert!(back.warnings[0].starts_with("offset ") && back.warnings[0].contains("79 bytes"));
}

/// The noisy fixture (byte error rate 1e-3) as a logic analyser on the line would import it,
/// one channel, a byte every 10 µs within a run and runs joined across gaps of up to 30 µs,
/// decodes to the same feedback and request times as its two channels, period for period.
/// Up to 3.3 s: at 3.332 s three servos answer at once (a corrupted LEN made them swallow
/// the READs before), which one channel cannot hold.
#[test]
fn the_noisy_fixture_on_one_channel_decodes_as_on_two() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/jump-noise-1e-3.cap"
    );
    let two = text::read(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut one = Capture::default();
    for run in two.runs.iter().filter(|r| r.t < 3.3) {
        if run.direction == Direction::Telemetry {
            continue; // not on the RS-485 line
        }
        for (k, b) in run.bytes.iter().enumerate() {
            let t = run.t + k as f64 * BYTE_S;
            one.push(t, Direction::Unknown, &[*b], import::RUN_GAP_S);
        }
    }
    let two = Capture {
        runs: two.runs.into_iter().filter(|r| r.t < 3.3).collect(),
        ..Default::default()
    };
    let (p1, p2) = (periods(&decode(&one)), periods(&decode(&two)));
    let mut timed = 0;
    assert_eq!(p1.len(), p2.len());
    assert!(p2.len() > 300, "{}", p2.len());
    for (k, (a, b)) in p1.iter().zip(&p2).enumerate() {
        assert!((a.t - b.t).abs() < 1e-9, "period {k}: {} vs {}", a.t, b.t);
        let ids = |p: &frames::Period| p.feedback.iter().map(|(id, _)| *id).collect::<Vec<_>>();
        assert_eq!(ids(a), ids(b), "period {k}");
        for ((_, fa), (_, fb)) in a.feedback.iter().zip(&b.feedback) {
            assert_eq!(fa.present_position, fb.present_position, "period {k}");
            if let (Some(ea), Some(eb)) = (fa.request_end, fb.request_end) {
                assert!((ea - eb).abs() < 1e-9, "period {k}: {ea} vs {eb}");
                timed += 1;
            }
        }
    }
    // Every request opens a run on two channels; on one, each opens or closes a joined run.
    let readings: usize = p2.iter().map(|p| p.feedback.len()).sum();
    assert_eq!(timed, readings);
}
