//! The ATmega128 image computes what the host build computes: the synthetic-feedback image
//! (`boards/atmega128 --features synthetic`, the same `Firmware::period` on the readings of
//! `brail_firmware::synthetic`, a whole jump without a bus) runs under simavr for 700
//! periods, and its telemetry records, with their fields' f32 bits (`synthetic::exact`: the
//! records' fixed point alone hides differences in the last bits), must equal, byte for byte,
//! those of the same firmware built for the host on the same readings. So the chip's float routines (avr-libc's and the
//! board's own in assembly), its memory routines and the AVR code generation change nothing
//! the records show, through Ready, the takeoff, the liftoff test, the flight, the impact and
//! standing.
//!
//! The image and `target/simavr/cycles` are built by `./scripts/test` (BRAIL_MCU_REQUIRED=1:
//! then a missing one fails the test; a plain `cargo test` skips).

use brail_firmware::app::product_firmware;
use brail_firmware::supervisor::Phase;
use brail_firmware::synthetic;
use brail_firmware::telemetry::{decode, RECORD_LEN};

/// A period's bytes from the image: the record, then its fields' f32 bits.
const STRIDE: usize = RECORD_LEN + synthetic::EXACT_LEN;
use brail_hil_tests::{run_synthetic, stack_margin, synthetic_atmega128, workspace_root as root};

const PERIODS: u16 = 700;

/// The host build's records of the synthetic periods 1 ..= `n`.
fn host_records(n: usize) -> Vec<u8> {
    let mut fw = product_firmware();
    let mut out = Vec::with_capacity(n * STRIDE);
    for k in 1..=n as u16 {
        let record = fw.period(&synthetic::input(&fw, k)).telemetry;
        out.extend_from_slice(&record.to_bytes());
        out.extend_from_slice(&synthetic::exact(&record));
    }
    out
}

#[test]
fn the_atmega128_image_gives_the_host_builds_records_through_a_jump() {
    let Some((cycles, elf)) = synthetic_atmega128() else {
        return;
    };
    let dir = root().join("target/avr-synthetic");
    std::fs::create_dir_all(&dir).expect("the test's directory");
    let file = dir.join("telemetry.bin");
    let stdout = run_synthetic(&cycles, &elf, u32::from(PERIODS), &file);
    // The stack over the whole run, start-up included: the 256 B the tools require. The
    // periods' peak at the product image's depth is checked with the product's own run
    // (mcu.rs, `atmega128_product_stack_through_the_flight`).
    let margin = stack_margin(&stdout).expect("the counter prints the stack peak and its margin");
    eprintln!("atmega128 synthetic image: stack margin {margin} B over the whole run");
    assert!(
        margin >= 256,
        "stack margin {margin} B over the synthetic run"
    );
    let chip = std::fs::read(&file).expect("the chip's records");
    // The last period's record may not have left the UART when the counter stopped.
    let n = chip.len() / STRIDE;
    assert!(
        n + 1 >= PERIODS as usize,
        "{n} records of {PERIODS} periods"
    );
    let host = host_records(n);
    let phases: Vec<Phase> = host
        .chunks(STRIDE)
        .map(|r| decode(r).expect("a host record decodes").phase)
        .collect();
    for phase in [
        Phase::Ready,
        Phase::Takeoff,
        Phase::Flight,
        Phase::Touchdown,
        Phase::Standing,
    ] {
        assert!(
            phases.contains(&phase),
            "the synthetic run reaches {phase:?}"
        );
    }
    for (i, (c, h)) in chip.chunks(STRIDE).zip(host.chunks(STRIDE)).enumerate() {
        assert!(
            c == h,
            "period {} ({:?}) differs:\n chip {:?} {:02x?}\n host {:?} {:02x?}",
            i + 1,
            phases[i],
            decode(c),
            &c[RECORD_LEN..],
            decode(h),
            &h[RECORD_LEN..]
        );
    }
    eprintln!("atmega128: {n} periods' records and f32 fields equal to the host build's");
}
