; __addsf3 and __subsf3, the f32 add and subtract, for the ATmega128 (avr-gcc ABI: a in
; r25:r22, b in r21:r18, the result in r25:r22; r18-r27, r30, r31, r0 and T are the callee's).
;
; Why: with the multiply (fmul.s) the adds are the largest float cost of a period
; (docs/firmware.md §10, round 7). avr-libc's __addsf3 goes through three calls (__addsf3 →
; __addsf3x → __fp_split3, then __fp_round) and a general unpacking; this one does the common
; case in one routine: both operands normal (or the smaller one zero, or both), the larger one's
; exponent in 26 ... 252, so that the result is normal, rounded to nearest even (IEEE 754).
; Everything else goes to avr-libc's own routine with the operands as given, so the result
; is bit for bit avr-libc's for every input (tools/simavr/routines_check.c checks it under
; simavr).
;
; Included by boards/atmega128/src/routines.rs (global_asm!) and assembled by avr-gcc for the
; check: the syntax is the part both assemblers share.

        .section .text.__addsf3,"ax",@progbits
        .global __addsf3
        .type   __addsf3, @function
        .global __subsf3
        .type   __subsf3, @function
; The cases the entry hands over, before it (within its branches' range), under their own
; symbol so that a profile tells them apart.
        .type   __addsf3_special, @function
__addsf3_special:
.Ladd_both_small:
        ; Two zeros: -0 only if both are (round to nearest); a subnormal goes slow.
        mov     r27, r24
        andi    r27, 0x7F
        or      r27, r23
        or      r27, r22
        brne    .Ladd_slow
        mov     r27, r20
        andi    r27, 0x7F
        or      r27, r19
        or      r27, r18
        brne    .Ladd_slow
        and     r25, r21
        ret
.Ladd_slow:
        ; avr-libc's __addsf3 (libm's addsf3.o) on the operands as given (T: they were
        ; swapped; avr-libc's NaN keeps bytes of the operands, so the order shows there).
        brtc    .Ladd_reference
        movw    r26, r22
        movw    r22, r18
        movw    r18, r26
        movw    r26, r24
        movw    r24, r20
        movw    r20, r26
.Ladd_reference:
        clr     r27
        clr     r26
        call    __addsf3x
        jmp     __fp_round
__subsf3:
        subi    r21, 0x80               ; a - b = a + (-b)
__addsf3:
        ; Order by magnitude, |a| >= |b| (the bits without the sign compare as the values);
        ; T says swapped until the commit.
        clt
        mov     r26, r25
        andi    r26, 0x7F
        mov     r27, r21
        andi    r27, 0x7F
        cp      r22, r18
        cpc     r23, r19
        cpc     r24, r20
        cpc     r26, r27
        brsh    .Ladd_ordered
        set
        movw    r26, r22
        movw    r22, r18
        movw    r18, r26
        movw    r26, r24
        movw    r24, r20
        movw    r20, r26
.Ladd_ordered:
        ; Biased exponents: ea in r26, eb in r27.
        mov     r26, r24
        lsl     r26
        mov     r26, r25
        rol     r26
        cpi     r26, 0xFF
        breq    .Ladd_slow              ; inf or NaN (b then is one too, or smaller)
        mov     r27, r20
        lsl     r27
        mov     r27, r21
        rol     r27
        brne    .Ladd_normal_b
        ; b is zero or subnormal (so is a if ea = 0).
        tst     r26
        breq    .Ladd_both_small
        mov     r27, r20
        andi    r27, 0x7F
        or      r27, r19
        or      r27, r18
        brne    .Ladd_slow              ; subnormal
        ret                             ; a + (+-0) = a, a normal
.Ladd_normal_b:
        ; The result's exponent stays in 1 ... 254: a cancellation takes it down by at most
        ; 24 (then exact), a carry and the rounding up by at most 1 each.
        cpi     r26, 26
        brlo    .Ladd_slow
        cpi     r26, 253
        brsh    .Ladd_slow
        sub     r27, r26
        neg     r27                     ; d = ea - eb >= 0
        cpi     r27, 26
        brlo    .Ladd_commit
        ret                             ; |b| < ulp(a) / 4: the sum rounds to a
.Ladd_commit:
        ; The sign is a's (T), bit 7 of r31 says subtract. The mantissas with their hidden
        ; bits and one extension byte each: a r24:r23:r22:r25 (r25 = 0), b r20:r19:r18:r21,
        ; and b's bits shifted out below the extension OR-ed into the sticky byte r30.
        bst     r25, 7
        mov     r31, r25
        eor     r31, r21
        ori     r24, 0x80
        ori     r20, 0x80
        clr     r25
        clr     r21
        clr     r30
        cpi     r27, 8
        brlo    .Ladd_bits
.Ladd_bytes:
        or      r30, r21
        mov     r21, r18
        mov     r18, r19
        mov     r19, r20
        clr     r20
        subi    r27, 8
        cpi     r27, 8
        brsh    .Ladd_bytes
.Ladd_bits:
        tst     r27
        breq    .Ladd_aligned
.Ladd_bit:
        lsr     r20
        ror     r19
        ror     r18
        ror     r21
        brcc    .Ladd_kept
        ldi     r30, 1
.Ladd_kept:
        dec     r27
        brne    .Ladd_bit
.Ladd_aligned:
        sbrc    r31, 7
        rjmp    .Ladd_sub
        add     r25, r21
        adc     r22, r18
        adc     r23, r19
        adc     r24, r20
        brcc    .Ladd_round
        ; A carry out: one bit right, one up in the exponent.
        ror     r24
        ror     r23
        ror     r22
        ror     r25
        brcc    .Ladd_carried
        ldi     r30, 1
.Ladd_carried:
        inc     r26
        rjmp    .Ladd_round
.Ladd_sub:
        ; b's sticky bits make it a little larger than its 32 bits: take one more unit off,
        ; and the remainder (under one unit) keeps the sticky byte nonzero.
        cp      r1, r30
        sbc     r25, r21
        sbc     r22, r18
        sbc     r23, r19
        sbc     r24, r20
        breq    .Ladd_zero              ; |a| = |b|: exact zero (Z from cp when r30 = 0)
.Ladd_normalise:
        sbrc    r24, 7
        rjmp    .Ladd_round
        lsl     r25
        rol     r22
        rol     r23
        rol     r24
        dec     r26
        rjmp    .Ladd_normalise
.Ladd_round:
        ; r25:r22 = sign | exponent | mantissa without the hidden bit; the extension byte
        ; (guard bit 7) to r27.
        mov     r27, r25
        mov     r25, r26
        lsl     r24
        lsr     r25
        ror     r24
        bld     r25, 7
        ; Round to nearest, ties to even; a carry out of the mantissa moves into the
        ; exponent (254 at most, normal).
        sbrs    r27, 7
        ret
        andi    r27, 0x7F
        or      r27, r30
        brne    .Ladd_up
        sbrs    r22, 0
        ret
.Ladd_up:
        subi    r22, 0xFF
        sbci    r23, 0xFF
        sbci    r24, 0xFF
        sbci    r25, 0xFF
        ret
.Ladd_zero:
        ; x - x = +0 (round to nearest).
        clr     r22
        clr     r23
        movw    r24, r22
        ret
        .size   __addsf3, . - __addsf3
        .size   __subsf3, . - __subsf3
        .size   __addsf3_special, __subsf3 - __addsf3_special
