//! The compiler's runtime routines that a period spends most in, in assembly
//! (docs/firmware.md §10, round 7). The linker takes these instead of avr-libc's
//! (.cargo/config.toml no longer forces those in); `tools/simavr/routines_check.c` compares
//! them with avr-libc's, and with byte loops, under simavr (hil-tests/tests/avr_routines.rs).
//!
//! * `__mulsf3`, `__addsf3`, `__subsf3` (`fmul.s`, `fadd.s`): avr-libc's results bit for bit,
//!   in one routine on the common case; subnormals, infinities, NaN and results out of the
//!   normal range go to avr-libc's `__mulsf3x`, `__addsf3x` and `__fp_round` with the
//!   operands as given.
//! * `__cmpsf2`, `__lesf2`, `__ltsf2`, `__eqsf2`, `__nesf2`, `__gesf2`, `__gtsf2`,
//!   `__unordsf2` (`fcmp.s`): avr-libc's results, without its general unpacking
//!   (docs/firmware.md §10, round 17).
//! * `memcpy`, `memset` (`mem.s`): unrolled by eight, for the compiler's struct copies.
//! * `__mulsi3` (`imul.s`): the 32-bit integer multiply with its MULs in line instead of
//!   libgcc's two nested calls, for the fixed-point sine/cosine's 16 × 16 products.
//! * `brail_progmem_copy` (`progmem.s`): bytes from flash (LPM) to RAM, for the start-up
//!   tables kept out of RAM (board.rs, `startup_tables`).

core::arch::global_asm!(include_str!("fmul.s"));
core::arch::global_asm!(include_str!("fadd.s"));
core::arch::global_asm!(include_str!("fcmp.s"));
core::arch::global_asm!(include_str!("mem.s"));
core::arch::global_asm!(include_str!("imul.s"));
core::arch::global_asm!(include_str!("progmem.s"));
