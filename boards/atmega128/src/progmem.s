; brail_progmem_copy(dst, src, n): copies n bytes from flash (src, a byte address below
; 64 KB, read with LPM) to RAM (dst), for the ATmega128 (avr-gcc ABI: dst in r25:r24, src in
; r23:r22, n in r21:r20; r0, r20-r27, r30, r31 are the callee's, r1 stays zero).
;
; Why: the ATmega128 keeps every constant in RAM (the linker copies .data from flash at
; reset); the start-up tables are kept in .progmem.data instead and copied into the frame
; that builds the firmware from them (board.rs, `startup_tables`; docs/firmware.md §10,
; round 11). The progmem sections come first after the vectors, so below 64 KB: LPM, not
; ELPM, reaches them.
;
; Included by boards/atmega128/src/routines.rs (global_asm!).

        .section .text.brail_progmem_copy,"ax",@progbits
        .global brail_progmem_copy
        .type   brail_progmem_copy, @function
brail_progmem_copy:
        movw    r30, r22                ; Z = src
        movw    r26, r24                ; X = dst
.Lpm_test:
        cp      r20, r1
        cpc     r21, r1
        breq    .Lpm_done
        lpm     r0, Z+
        st      X+, r0
        subi    r20, 1
        sbci    r21, 0
        rjmp    .Lpm_test
.Lpm_done:
        ret
        .size   brail_progmem_copy, . - brail_progmem_copy
