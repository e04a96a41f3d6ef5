; __mulsf3, the f32 multiply, for the ATmega128 (AVR with MUL; avr-gcc ABI: a in r25:r22, b in
; r21:r18, the product in r25:r22; r18-r27, r30, r31, r0 and T are the callee's, r1 is zero
; again on return).
;
; Why: the float multiply was a quarter of a period's cycles (docs/firmware.md §10, round 7).
; avr-libc's __mulsf3 reaches the same 9-MUL product through three calls (__mulsf3 →
; __mulsf3x → __fp_split3, then __fp_round) and a general unpacking; this one does the common
; case in one routine: both operands normal and the result normal, rounded to nearest even
; (IEEE 754), and a zero times a finite number (common: rates and commands at rest).
; Everything else (subnormals, infinities, NaN, overflow, underflow) goes to avr-libc's own
; routine with the operands untouched, so the result is bit for bit avr-libc's for every
; input (tools/simavr/routines_check.c checks it under simavr).
;
; Included by boards/atmega128/src/routines.rs (global_asm!) and assembled by avr-gcc for the
; check: the syntax is the part both assemblers share.

        .section .text.__mulsf3,"ax",@progbits
        .global __mulsf3
        .type   __mulsf3, @function
; The cases the entry hands over, before it (within its branches' range), under their own
; symbol so that a profile tells them apart.
        .type   __mulsf3_special, @function
__mulsf3_special:
.Lmul_slow:
        ; avr-libc's __mulsf3 (libm's mulsf3.o), with the operands untouched.
        call    __mulsf3x
        jmp     __fp_round
.Lmul_a_small:
        ; ea = 0: a zero gives a signed zero unless b is inf or NaN; a subnormal goes slow.
        mov     r26, r24
        andi    r26, 0x7F
        or      r26, r23
        or      r26, r22
        brne    .Lmul_slow
        mov     r27, r20
        lsl     r27
        mov     r27, r21
        rol     r27
        cpi     r27, 0xFF
        breq    .Lmul_slow
        rjmp    .Lmul_zero
.Lmul_b_small:
        ; eb = 0 with a normal: a zero b gives a signed zero.
        mov     r27, r20
        andi    r27, 0x7F
        or      r27, r19
        or      r27, r18
        brne    .Lmul_slow
.Lmul_zero:
        eor     r25, r21
        andi    r25, 0x80
        clr     r24
        clr     r23
        clr     r22
        ret
__mulsf3:
        ; Biased exponents: ea in r26, eb in r27 (bit 0 is the top bit of byte 2).
        mov     r26, r24
        lsl     r26
        mov     r26, r25
        rol     r26
        breq    .Lmul_a_small           ; ea = 0: zero or subnormal
        cpi     r26, 0xFF
        breq    .Lmul_slow              ; ea = 255: inf or NaN
        mov     r27, r20
        lsl     r27
        mov     r27, r21
        rol     r27
        breq    .Lmul_b_small
        cpi     r27, 0xFF
        breq    .Lmul_slow
        ; The result's biased exponent before rounding is ea + eb - 127, plus 1 when the
        ; mantissa product reaches 2^47. Keep to 1 ... 253 (rounding can then carry at most
        ; to 254, still normal): 128 <= ea + eb <= 379, i.e. r31:r30 = ea + eb - 128 in 0 ... 251.
        mov     r30, r26
        clr     r31
        add     r30, r27
        adc     r31, r1
        subi    r30, 128
        sbci    r31, 0
        tst     r31                     ; (sbci's Z is the pair's: test the high byte)
        brne    .Lmul_slow              ; below 0 or above 255
        cpi     r30, 252
        brsh    .Lmul_slow
        ; Committed: the sign in T, the exponent in r25, the hidden bits set.
        mov     r27, r25
        eor     r27, r21
        bst     r27, 7
        mov     r25, r30
        ori     r24, 0x80
        ori     r20, 0x80
        ; P = (r24:r23:r22) * (r20:r19:r18), 48 bits: p5 r18, p4 r22, p3 r27, p2 r26, p1 r31,
        ; p0 r30. The a0 and b0 products first, so that r22 and r18 are free to take p4, p5.
        mul     r22, r18                ; a0 b0 @ 0
        movw    r30, r0
        clr     r26
        mul     r23, r18                ; a1 b0 @ 1
        add     r31, r0
        adc     r26, r1
        clr     r27
        mul     r22, r19                ; a0 b1 @ 1
        add     r31, r0
        adc     r26, r1
        adc     r27, r27
        mul     r22, r20                ; a0 b2 @ 2 (a0 done)
        clr     r22
        add     r26, r0
        adc     r27, r1
        adc     r22, r22
        mul     r24, r18                ; a2 b0 @ 2 (b0 done: r18 is zero until p5)
        clr     r18
        add     r26, r0
        adc     r27, r1
        adc     r22, r18
        mul     r23, r19                ; a1 b1 @ 2
        add     r26, r0
        adc     r27, r1
        adc     r22, r18
        mul     r24, r19                ; a2 b1 @ 3 (b1 done)
        add     r27, r0
        adc     r22, r1
        adc     r18, r18
        clr     r19
        mul     r23, r20                ; a1 b2 @ 3
        add     r27, r0
        adc     r22, r1
        adc     r18, r19
        mul     r24, r20                ; a2 b2 @ 4
        add     r22, r0
        adc     r18, r1
        clr     r1
        ; Normalise: P in [2^46, 2^48). Below 2^47, shift P left once; at or above, one more
        ; in the exponent. The mantissa is then p5:p4:p3, the guard bit p2.7, the sticky
        ; bits the rest of p2, p1 and p0.
        sbrc    r18, 7
        rjmp    .Lmul_high
        lsl     r30
        rol     r31
        rol     r26
        rol     r27
        rol     r22
        rol     r18
        inc     r25                     ; ea + eb - 127
        rjmp    .Lmul_pack
.Lmul_high:
        subi    r25, 0xFE               ; ea + eb - 126
.Lmul_pack:
        ; r25:r22 = sign | exponent | mantissa without the hidden bit.
        mov     r24, r18
        mov     r23, r22
        mov     r22, r27
        lsl     r24
        lsr     r25
        ror     r24
        bld     r25, 7
        ; Round to nearest, ties to even. A carry out of the mantissa moves into the
        ; exponent, which is the right result (254 at most, normal).
        sbrs    r26, 7
        ret                             ; guard 0: exact or below half
        andi    r26, 0x7F
        or      r26, r31
        or      r26, r30
        brne    .Lmul_up                ; above half
        sbrs    r22, 0
        ret                             ; a tie, and even already
.Lmul_up:
        subi    r22, 0xFF
        sbci    r23, 0xFF
        sbci    r24, 0xFF
        sbci    r25, 0xFF
        ret
        .size   __mulsf3, . - __mulsf3
        .size   __mulsf3_special, __mulsf3 - __mulsf3_special
