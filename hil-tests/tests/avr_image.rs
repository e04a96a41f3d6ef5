//! The flashable ATmega128 image: `./scripts/test` (scripts/toolchains.sh
//! `build_board_images`) writes the product ELF as Intel HEX for avrdude or the ROBOTIS
//! bootloader (docs/firmware.md §10, "Flashing the ATmega128"). This checks that the HEX file
//! is well formed (every record's checksum, one end record), that it holds exactly the
//! ELF's flash contents (.text and .data's load image, from address 0), that it starts with
//! the reset vector's JMP, and that it ends below the largest boot section, so that flashing
//! it through a bootloader cannot overwrite the bootloader.

use brail_hil_tests::{required, workspace_root as root};
use std::process::Command;

/// The ATmega128's largest boot section (BOOTSZ = 00: 4096 words) starts at word 0xF000,
/// byte 0x1E000 (ATmega128 datasheet, "Boot Loader Support", boot size configuration).
const BOOT_SECTION_START: usize = 0x1E000;

/// The bytes of an Intel HEX file by address (data records, with type 02/04 extended
/// addresses), or what is wrong with it.
fn parse_ihex(text: &str) -> Result<Vec<(usize, Vec<u8>)>, String> {
    let mut chunks = Vec::new();
    let mut base = 0usize;
    let mut ended = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim_end();
        let hex = line
            .strip_prefix(':')
            .ok_or(format!("line {}: no ':'", n + 1))?;
        if hex.len() % 2 != 0 {
            return Err(format!("line {}: odd length", n + 1));
        }
        let bytes: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16))
            .collect::<Result<_, _>>()
            .map_err(|e| format!("line {}: {e}", n + 1))?;
        if bytes.len() < 5 || bytes.len() != 5 + bytes[0] as usize {
            return Err(format!("line {}: length does not match its count", n + 1));
        }
        if bytes.iter().fold(0u8, |s, b| s.wrapping_add(*b)) != 0 {
            return Err(format!("line {}: checksum", n + 1));
        }
        if ended {
            return Err(format!("line {}: after the end record", n + 1));
        }
        let addr = u16::from_be_bytes([bytes[1], bytes[2]]) as usize;
        let data = &bytes[4..bytes.len() - 1];
        match bytes[3] {
            0 => chunks.push((base + addr, data.to_vec())),
            1 => ended = true,
            2 => base = (u16::from_be_bytes([data[0], data[1]]) as usize) << 4,
            4 => base = (u16::from_be_bytes([data[0], data[1]]) as usize) << 16,
            t => return Err(format!("line {}: record type {t}", n + 1)),
        }
    }
    if !ended {
        return Err("no end record".into());
    }
    Ok(chunks)
}

/// The chunks laid out from address 0 (gaps and overlaps are errors: the linker's image is
/// one block).
fn flat(chunks: &[(usize, Vec<u8>)]) -> Result<Vec<u8>, String> {
    let mut image = Vec::new();
    for (addr, data) in chunks {
        if *addr != image.len() {
            return Err(format!("record at {addr:#x}, expected {:#x}", image.len()));
        }
        image.extend_from_slice(data);
    }
    Ok(image)
}

#[test]
fn the_intel_hex_parser_rejects_what_is_not_a_whole_file() {
    let good = ":0400000001020304F2\n:00000001FF\n";
    assert_eq!(flat(&parse_ihex(good).unwrap()).unwrap(), vec![1, 2, 3, 4]);
    for bad in [
        ":0400000001020304F3\n:00000001FF\n", // checksum
        ":0400000001020304F2\n",              // no end record
        ":0500000001020304F2\n:00000001FF\n", // count
        "0400000001020304F2\n:00000001FF\n",  // no ':'
    ] {
        assert!(parse_ihex(bad).is_err(), "{bad}");
    }
    let gap = ":0100000001FE\n:01000200FFFE\n:00000001FF\n";
    assert!(flat(&parse_ihex(gap).unwrap()).is_err());
}

#[test]
fn atmega128_hex_is_the_elfs_flash_image_below_the_boot_section() {
    let release = root().join("boards/atmega128/target/avr-none/release");
    let Some(hex) = required(
        release.join("brail-board-atmega128.hex"),
        "the ATmega128 HEX image",
    ) else {
        return;
    };
    let elf = release.join("brail-board-atmega128.elf");
    let text = std::fs::read_to_string(&hex).expect("the HEX file reads");
    let image = flat(&parse_ihex(&text).expect("well-formed Intel HEX")).expect("one block");

    let bin = std::env::temp_dir().join(format!("brail-avr-image-{}.bin", std::process::id()));
    let status = Command::new("avr-objcopy")
        .args(["-O", "binary", "-R", ".eeprom"])
        .arg(&elf)
        .arg(&bin)
        .status()
        .expect("avr-objcopy runs (./scripts/test installs binutils-avr)");
    assert!(status.success());
    let want = std::fs::read(&bin).expect("the ELF's flash image");
    let _ = std::fs::remove_file(&bin);

    assert!(
        image == want,
        "the HEX ({} B) is not the ELF's flash image ({} B): rebuild with ./scripts/test",
        image.len(),
        want.len()
    );
    // The reset vector: JMP (1001 010k kkkk 110k), little-endian words.
    let first = u16::from_le_bytes([image[0], image[1]]);
    assert_eq!(
        first & 0xFE0E,
        0x940C,
        "vector 0 is not a JMP: {first:#06x}"
    );
    println!(
        "ATmega128 HEX: {} B of flash, {} B below the boot section at {BOOT_SECTION_START:#x}",
        image.len(),
        BOOT_SECTION_START - image.len().min(BOOT_SECTION_START)
    );
    assert!(
        image.len() <= BOOT_SECTION_START,
        "{} B reaches into the boot section at {BOOT_SECTION_START:#x}",
        image.len()
    );
}
