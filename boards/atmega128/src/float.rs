//! The image's f32 multiply, add and subtract in assembly (`fmul.s`, `fadd.s`): avr-libc's
//! results bit for bit, in fewer cycles on the common case (docs/firmware.md §10, round 7).
//! The linker takes these `__mulsf3`, `__addsf3` and `__subsf3` instead of avr-libc's
//! (.cargo/config.toml no longer forces those in); zeros, subnormals, infinities, NaN and
//! results out of the normal range go to avr-libc's `__mulsf3x`, `__addsf3x` and
//! `__fp_round` with the operands as given. `tools/simavr/float_check.c` compares them with
//! avr-libc's under simavr (hil-tests/tests/avr_float.rs).

core::arch::global_asm!(include_str!("fmul.s"));
core::arch::global_asm!(include_str!("fadd.s"));
