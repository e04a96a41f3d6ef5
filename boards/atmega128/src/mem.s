; memcpy and memset for the ATmega128 (avr-gcc ABI: dest in r25:r24, which is returned; the
; source or the fill byte in r23:r22; the count in r21:r20).
;
; Why: the compiler copies structs (matrices, the period's records) with memcpy, ≈ 3 KB a
; period, and avr-libc's loop takes 8 cycles a byte (docs/firmware.md §10, round 7). These
; do the count's low three bits one byte at a time, then blocks of eight: 4.5 cycles a byte
; for memcpy, 2.5 for memset. Checked against byte loops by tools/simavr/routines_check.c.
;
; Included by boards/atmega128/src/routines.rs (global_asm!) and assembled by avr-gcc for the
; check: the syntax is the part both assemblers share.

        .section .text.memcpy,"ax",@progbits
        .global memcpy
        .type   memcpy, @function
memcpy:
        movw    r30, r22                ; Z = source
        movw    r26, r24                ; X = destination
        mov     r18, r20
        andi    r18, 7
        breq    .Lcpy_blocks
.Lcpy_byte:
        ld      r0, Z+
        st      X+, r0
        dec     r18
        brne    .Lcpy_byte
.Lcpy_blocks:
        lsr     r21                     ; count / 8
        ror     r20
        lsr     r21
        ror     r20
        lsr     r21
        ror     r20
        cp      r20, r1
        cpc     r21, r1
        breq    .Lcpy_done
.Lcpy_block:
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        ld      r0, Z+
        st      X+, r0
        subi    r20, 1
        sbci    r21, 0
        brne    .Lcpy_block
.Lcpy_done:
        ret
        .size   memcpy, . - memcpy

        .section .text.memset,"ax",@progbits
        .global memset
        .type   memset, @function
memset:
        movw    r26, r24                ; X = destination
        mov     r18, r20
        andi    r18, 7
        breq    .Lset_blocks
.Lset_byte:
        st      X+, r22
        dec     r18
        brne    .Lset_byte
.Lset_blocks:
        lsr     r21
        ror     r20
        lsr     r21
        ror     r20
        lsr     r21
        ror     r20
        cp      r20, r1
        cpc     r21, r1
        breq    .Lset_done
.Lset_block:
        st      X+, r22
        st      X+, r22
        st      X+, r22
        st      X+, r22
        st      X+, r22
        st      X+, r22
        st      X+, r22
        st      X+, r22
        subi    r20, 1
        sbci    r21, 0
        brne    .Lset_block
.Lset_done:
        ret
        .size   memset, . - memset
