; The f32 compares __cmpsf2, __lesf2, __ltsf2, __eqsf2, __nesf2, __gesf2, __gtsf2 and
; __unordsf2 for the ATmega128 (avr-gcc ABI: a in r25:r22, b in r21:r18, the result in r24;
; r18-r27, r30, r31, r0 and T are the callee's).
;
; Why: a period makes about a hundred compares (the finiteness checks, the limits, the
; envelope; docs/firmware.md §10, round 17). avr-libc's call __fp_cmp, which unpacks both
; operands in general before it compares: ~43 cycles each with the call. This one tests the
; exponents for NaN with one compare each in the common case and compares the bit patterns.
; The results are avr-libc's, in r24: -1, 0 or 1 for a < b, a = b (+0 = -0), a > b, and for an
; unordered pair (either operand NaN) 1 from __cmpsf2 ... __nesf2 and -1 from __gesf2 and
; __gtsf2; __unordsf2 gives r25:r24 = -1 for an unordered pair and 0 otherwise
; (tools/simavr/routines_check.c checks every entry against avr-libc's under simavr).
;
; Included by boards/atmega128/src/routines.rs (global_asm!) and assembled by avr-gcc for the
; check: the syntax is the part both assemblers share.

        .section .text.__cmpsf2,"ax",@progbits
        .global __unordsf2
        .type   __unordsf2, @function
        .global __gesf2
        .type   __gesf2, @function
        .global __gtsf2
        .type   __gtsf2, @function
        .global __cmpsf2
        .type   __cmpsf2, @function
        .global __lesf2
        .type   __lesf2, @function
        .global __ltsf2
        .type   __ltsf2, @function
        .global __eqsf2
        .type   __eqsf2, @function
        .global __nesf2
        .type   __nesf2, @function
__unordsf2:
        set                     ; T: the NaN test alone
        ldi     r30, 0xFF       ; the result for an unordered pair
        rjmp    .Lcheck
__gesf2:
__gtsf2:
        ldi     r30, 0xFF
        rjmp    .Lordered
__cmpsf2:
__lesf2:
__ltsf2:
__eqsf2:
__nesf2:
        ldi     r30, 1
.Lordered:
        clt
; The body the entries share, under its own symbol so that a profile names it.
        .type   brail_fcmp, @function
brail_fcmp:
.Lcheck:
        ; NaN: the exponent 255 and a mantissa. The exponent's top seven bits are all ones
        ; only for 254 and 255, so a finite operand takes one compare.
        mov     r26, r25
        andi    r26, 0x7F
        cpi     r26, 0x7F
        breq    .La_high
.Lcheck_b:
        mov     r27, r21
        andi    r27, 0x7F
        cpi     r27, 0x7F
        breq    .Lb_high
.Lboth_ordered:
        brts    .Lzero
        ; Signs that differ: equal only if both are zero, else the positive one is larger.
        mov     r0, r25
        eor     r0, r21
        brmi    .Lsigns
        ; The same sign: the bit patterns order the magnitudes.
        cp      r22, r18
        cpc     r23, r19
        cpc     r24, r20
        cpc     r25, r21
        breq    .Lzero
        sbc     r24, r24        ; -1 if |a| < |b|, else 0
        ori     r24, 1          ; -1 or 1
        sbrc    r21, 7
        neg     r24             ; both negative: the larger magnitude is the smaller number
        ret
.Lsigns:
        or      r26, r27        ; the top bytes without their signs
        or      r26, r24
        or      r26, r23
        or      r26, r22
        or      r26, r20
        or      r26, r19
        or      r26, r18
        breq    .Lzero          ; +0 and -0
        ldi     r24, 1
        sbrc    r25, 7
        ldi     r24, 0xFF
        ret
.Lzero:
        clr     r24
        clr     r25
        ret
.La_high:
        ; The exponent 254 (r24 < 0x80) or 255: NaN if the mantissa is not zero.
        cpi     r24, 0x80
        brlo    .Lcheck_b
        brne    .Lunordered
        mov     r0, r23
        or      r0, r22
        breq    .Lcheck_b
        rjmp    .Lunordered
.Lb_high:
        cpi     r20, 0x80
        brlo    .Lboth_ordered
        brne    .Lunordered
        mov     r0, r19
        or      r0, r18
        breq    .Lboth_ordered
.Lunordered:
        mov     r24, r30
        mov     r25, r30
        ret
        .size   brail_fcmp, . - brail_fcmp
        .size   __unordsf2, __gesf2 - __unordsf2
        .size   __gesf2, __cmpsf2 - __gesf2
        .size   __gtsf2, __cmpsf2 - __gtsf2
        .size   __cmpsf2, brail_fcmp - __cmpsf2
        .size   __lesf2, brail_fcmp - __lesf2
        .size   __ltsf2, brail_fcmp - __ltsf2
        .size   __eqsf2, brail_fcmp - __eqsf2
        .size   __nesf2, brail_fcmp - __nesf2
