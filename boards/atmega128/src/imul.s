; __mulsi3, the 32-bit integer multiply (low 32 bits of the product, the same for signed and
; unsigned operands), for the ATmega128 (AVR with MUL; avr-gcc ABI: a in r25:r22, b in
; r21:r18, the product in r25:r22; r18-r27, r30, r31 and r0 are the callee's, r1 is zero
; again on return). This one changes only r0, r1 (zeroed again) and r18-r27.
;
; Why: the fixed-point sine/cosine (firmware model/trig.rs, `kernels_q18`) makes 11 products
; of 16-bit factors per call, which LLVM widens to a 32 × 32 multiply, and libgcc's __mulsi3
; reaches its 10 MULs through two nested calls (__mulsi3 → __muluhisi3 → __umulhisi3), about
; 70 cycles a product; a flight period spends ≈ 13 k cycles there (docs/firmware.md §10,
; round 8). This one makes the same product with the MULs in line: ≈ 30 cycles when both
; high words are zero, ≈ 45 otherwise. tools/simavr/routines_check.c checks it against a
; shift-and-add multiply under simavr.
;
; a = (ah, al) and b = (bh, bl) in 16-bit halves: a·b mod 2³² = al·bl + ((al·bh + ah·bl) mod
; 2¹⁶)·2¹⁶, and each 16-bit product is four 8 × 8 MULs (only the low byte of the top one is
; needed for the cross terms).
;
; Included by boards/atmega128/src/routines.rs (global_asm!) and assembled by avr-gcc for the
; check: the syntax is the part both assemblers share.

        .section .text.__mulsi3,"ax",@progbits
        .global __mulsi3
        .type   __mulsi3, @function
__mulsi3:
        ; The cross terms into r27:r26 while a's high half is still in r25:r24; none when
        ; both high halves are zero (the 16 × 16 products of the sine/cosine).
        clr     r26
        clr     r27
        mov     r0, r24
        or      r0, r25
        or      r0, r20
        or      r0, r21
        breq    .Llow
        mul     r24, r18                ; ah0·bl0
        movw    r26, r0
        mul     r25, r18                ; ah1·bl0 (low byte)
        add     r27, r0
        mul     r24, r19                ; ah0·bl1 (low byte)
        add     r27, r0
        mul     r22, r20                ; al0·bh0
        add     r26, r0
        adc     r27, r1
        mul     r23, r20                ; al1·bh0 (low byte)
        add     r27, r0
        mul     r22, r21                ; al0·bh1 (low byte)
        add     r27, r0
.Llow:
        ; al·bl, 16 × 16 → 32, into r25:r22 (al copied to r21:r20, b's high half is done).
        movw    r20, r22
        mul     r20, r18                ; al0·bl0
        movw    r22, r0
        mul     r21, r19                ; al1·bl1
        movw    r24, r0
        mul     r20, r19                ; al0·bl1
        add     r23, r0
        adc     r24, r1
        eor     r1, r1
        adc     r25, r1
        mul     r21, r18                ; al1·bl0
        add     r23, r0
        adc     r24, r1
        eor     r1, r1
        adc     r25, r1
        add     r24, r26
        adc     r25, r27
        ret
        .size   __mulsi3, .-__mulsi3
