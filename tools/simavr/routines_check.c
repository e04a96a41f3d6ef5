/* The ATmega128 board's assembly routines under simavr: the f32 multiply, add and subtract
 * (boards/atmega128/src/fmul.s, fadd.s) and the f32 compares (fcmp.s) against avr-libc's, bit
 * for bit, and memcpy and memset (mem.s) against byte loops. Built for the AVR with avr-gcc, the board's routines
 * renamed (objcopy --redefine-sym __mulsf3=fast_mulsf3, ...) so that avr-libc's own are the
 * reference: hil-tests/tests/avr_routines.rs builds it, runs `simavr -m atmega128` and reads
 * the report.
 * Prints on USART0 (simavr echoes it): one line per class, "class NAME tested N mismatches M",
 * the first mismatches as "mismatch A B got G want W" (hex bit patterns), then "done".
 *
 * The classes cover what the fast path decides on: random bit patterns (zeros, subnormals,
 * infinities and NaN included), normal operands over the whole exponent range, products at
 * the edges of the normal range (where the fast path hands over), close exponents
 * (cancellation) and far ones (alignment), mantissas with few significant bits (exact results
 * and exact ties, round half to even), zeros and subnormals, and sparse mantissas, which put
 * single bits on the guard, rounding and sticky positions. */
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <stddef.h>
#include <string.h>

typedef uint32_t (*binary_fn)(uint32_t, uint32_t);

/* Both take and return the bit patterns: the avr-gcc ABI passes a float and a uint32_t in
 * the same registers. The fast_ names are the board's routines, renamed. */
extern uint32_t fast_mulsf3(uint32_t, uint32_t);
extern uint32_t fast_addsf3(uint32_t, uint32_t);
extern uint32_t fast_subsf3(uint32_t, uint32_t);
extern void *fast_memcpy(void *, const void *, size_t);
extern void *fast_memset(void *, int, size_t);
extern uint32_t fast_mulsi3(uint32_t, uint32_t);
extern uint32_t __mulsf3(uint32_t, uint32_t);
extern uint32_t __addsf3(uint32_t, uint32_t);
extern uint32_t __subsf3(uint32_t, uint32_t);

/* The compares return their result in r24 (__unordsf2 in r25:r24, which is compared whole). */
typedef int8_t (*compare_fn)(uint32_t, uint32_t);
extern int8_t fast_cmpsf2(uint32_t, uint32_t), __cmpsf2(uint32_t, uint32_t);
extern int8_t fast_lesf2(uint32_t, uint32_t), __lesf2(uint32_t, uint32_t);
extern int8_t fast_ltsf2(uint32_t, uint32_t), __ltsf2(uint32_t, uint32_t);
extern int8_t fast_eqsf2(uint32_t, uint32_t), __eqsf2(uint32_t, uint32_t);
extern int8_t fast_nesf2(uint32_t, uint32_t), __nesf2(uint32_t, uint32_t);
extern int8_t fast_gesf2(uint32_t, uint32_t), __gesf2(uint32_t, uint32_t);
extern int8_t fast_gtsf2(uint32_t, uint32_t), __gtsf2(uint32_t, uint32_t);
extern int16_t fast_unordsf2(uint32_t, uint32_t), __unordsf2(uint32_t, uint32_t);

static uint32_t state = 0x2545F491UL;

static uint32_t xorshift32(void) {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
}

static void put(char c) {
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = c;
}

static void puts0(const char *s) {
    while (*s)
        put(*s++);
}

static void hex(uint32_t v) {
    for (int8_t i = 28; i >= 0; i -= 4)
        put("0123456789abcdef"[(v >> i) & 15]);
}

static void dec(uint32_t v) {
    char buf[11];
    int8_t n = 0;
    do {
        buf[n++] = '0' + v % 10;
        v /= 10;
    } while (v);
    while (n)
        put(buf[--n]);
}

static uint32_t with_exponent(uint32_t bits, int16_t e) {
    if (e < 0)
        e = 0;
    if (e > 255)
        e = 255;
    return (bits & 0x807FFFFFUL) | ((uint32_t)e << 23);
}

static int16_t exponent(uint32_t bits) { return (bits >> 23) & 0xFF; }

static int16_t spread(int16_t lo, int16_t hi) { return lo + (int16_t)(xorshift32() % (hi - lo + 1)); }

/* 1 to 13 significant mantissa bits (the top ones): exact results and ties. */
static uint32_t few_bits(uint32_t r) {
    uint8_t bits = 1 + xorshift32() % 13;
    return r & (0x80000000UL | 0x7F800000UL | (0x7FFFFFUL & ~(0x7FFFFFUL >> bits)));
}

/* The sign and exponent of `r`, and a mantissa of at most two set bits (and the hidden one):
 * shifted against each other, such operands put single bits on the guard, the rounding and
 * the sticky positions, which random mantissas almost never isolate. */
static uint32_t sparse(uint32_t r) {
    uint32_t m = 0;
    for (uint8_t n = xorshift32() % 3; n; n--)
        m |= 1UL << (xorshift32() % 23);
    return (r & 0xFF800000UL) | m;
}

enum op { MUL, ADD };

/* The second operand of a class, given the first (a random normal number unless the class
 * says otherwise). */
static uint32_t second(enum op op, uint8_t cls, uint32_t a) {
    uint32_t r = xorshift32();
    int16_t ea = exponent(a);
    switch (cls) {
    case 0: /* any bit pattern */
        return r;
    case 1: /* normal, any exponent */
        return with_exponent(r, spread(1, 254));
    case 2: /* results at the normal range's ends, where the fast path hands over */
        if (op == MUL)
            return with_exponent(r, spread(-4, 4) + ((r & 1) ? 127 : 381) - ea);
        return with_exponent(r, ea - spread(0, 3));
    case 3: /* close exponents: cancellation (add), products near 1 (mul) */
        if (op == MUL)
            return with_exponent(r, 254 - ea + spread(-2, 2));
        return with_exponent(r, ea - spread(0, 2));
    case 4: /* far exponents: alignment and the sticky bits (add) */
        return with_exponent(r, ea - spread(op == ADD ? 8 : 0, op == ADD ? 30 : 10));
    case 5: /* few mantissa bits: exact results and ties */
        if (op == MUL)
            return with_exponent(few_bits(r), spread(100, 155));
        return with_exponent(few_bits(r), ea - spread(0, 26));
    case 7: /* sparse mantissas: the rounding bits one at a time */
        return with_exponent(sparse(r), op == MUL ? spread(100, 155) : ea - spread(0, 27));
    default: /* zeros and subnormals */
        return (r & 1) ? (r & 0x80000000UL) : (r & 0x807FFFFFUL);
    }
}

static uint32_t first(enum op op, uint8_t cls) {
    uint32_t r = xorshift32();
    switch (cls) {
    case 0:
        return r;
    case 2:
        if (op == ADD)
            return with_exponent(r, (r & 1) ? spread(1, 30) : spread(245, 254));
        return with_exponent(r, spread(1, 254));
    case 7:
        return with_exponent(sparse(r), op == MUL ? spread(100, 155) : spread(1, 254));
    case 5:
        return with_exponent(few_bits(r), op == MUL ? spread(100, 155) : spread(1, 254));
    case 6: /* zeros and subnormals on either side, or both */
        if (r & 2)
            return (r & 1) ? (r & 0x80000000UL) : (r & 0x807FFFFFUL);
        return (r & 4) ? with_exponent(r, 255) : with_exponent(r, spread(1, 254));
    default:
        return with_exponent(r, spread(1, 254));
    }
}

/* One mismatch line: the operands, what the board's routine gave and the reference. */
static void report_mismatch(uint32_t a, uint32_t b, uint32_t got, uint32_t want) {
    puts0("mismatch ");
    hex(a);
    put(' ');
    hex(b);
    puts0(" got ");
    hex(got);
    puts0(" want ");
    hex(want);
    put('\n');
}

/* One class line, which hil-tests/tests/avr_routines.rs reads. */
static void report_class(const char *name, uint32_t tested, uint32_t mismatches) {
    puts0("class ");
    puts0(name);
    puts0(" tested ");
    dec(tested);
    puts0(" mismatches ");
    dec(mismatches);
    put('\n');
}

static void check(const char *name, enum op op, binary_fn fast, binary_fn reference,
                  uint8_t cls, uint32_t count) {
    uint32_t mismatches = 0;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t a = first(op, cls);
        uint32_t b = second(op, cls, a);
        if (xorshift32() & 1) {
            uint32_t t = a;
            a = b;
            b = t;
        }
        uint32_t got = fast(a, b), want = reference(a, b);
        if (got != want && mismatches++ < 8)
            report_mismatch(a, b, got, want);
    }
    report_class(name, count, mismatches);
}

/* Bit patterns where a compare decides: zeros, the smallest and largest normals, subnormals,
 * the infinities and NaNs next to them, and ones. */
static const uint32_t special[] = {
    0x00000000UL, 0x80000000UL, 0x00000001UL, 0x807FFFFFUL, 0x00800000UL, 0x80800000UL,
    0x7F7FFFFFUL, 0xFF7FFFFFUL, 0x7F800000UL, 0xFF800000UL, 0x7F800001UL, 0xFF800001UL,
    0x7FC00000UL, 0xFFFFFFFFUL, 0x7FFFFFFFUL, 0x7F807FFFUL, 0x3F800000UL, 0xBF800000UL,
};

static uint32_t special_or_random(void) {
    uint32_t r = xorshift32();
    return (r & 3) ? special[r % (sizeof special / sizeof special[0])] : xorshift32();
}

/* One compare class's pair. */
static void compare_pair(uint8_t cls, uint32_t *a, uint32_t *b) {
    uint32_t r = xorshift32();
    switch (cls) {
    case 0: /* any bit patterns */
        *a = r;
        *b = xorshift32();
        break;
    case 1: /* normal numbers, any exponents */
        *a = with_exponent(r, spread(1, 254));
        *b = with_exponent(xorshift32(), spread(1, 254));
        break;
    case 2: /* equal patterns (NaN among them) */
        *a = *b = (r & 1) ? r : special_or_random();
        break;
    case 3: /* neighbours: a few ulps apart, across zero and into the infinities too */
        *a = (r & 1) ? r : special_or_random();
        *b = *a + (int8_t)(xorshift32() & 0x0F) - 8;
        break;
    case 4: /* the same magnitude, the other sign */
        *a = (r & 1) ? r : special_or_random();
        *b = *a ^ 0x80000000UL;
        break;
    case 5: /* zeros and subnormals */
        *a = (r & 1) ? (r & 0x80000000UL) : (r & 0x807FFFFFUL);
        r = xorshift32();
        *b = (r & 1) ? (r & 0x80000000UL) : (r & 0x807FFFFFUL);
        break;
    case 6: /* the exponents 254 and 255: the NaN test's edge */
        *a = with_exponent(r & ((r & 2) ? 0x80000003UL : 0xFFFFFFFFUL), 254 + (r >> 8 & 1));
        r = xorshift32();
        *b = (r & 4) ? with_exponent(r & 0x807F0001UL, 254 + (r >> 8 & 1)) : special_or_random();
        break;
    default: /* the special patterns against each other and against random ones */
        *a = special_or_random();
        *b = special_or_random();
        break;
    }
}

static void check_compares(void) {
    static const char *const names[] = {"cmp-bits", "cmp-normal", "cmp-equal", "cmp-close",
                                        "cmp-signs", "cmp-zeros", "cmp-edges", "cmp-special"};
    static const compare_fn fast[] = {fast_cmpsf2, fast_lesf2, fast_ltsf2, fast_eqsf2,
                                      fast_nesf2, fast_gesf2, fast_gtsf2};
    static const compare_fn reference[] = {__cmpsf2, __lesf2, __ltsf2, __eqsf2,
                                           __nesf2, __gesf2, __gtsf2};
    for (uint8_t cls = 0; cls < 8; cls++) {
        uint32_t mismatches = 0;
        for (uint32_t i = 0; i < COUNT; i++) {
            uint32_t a, b;
            compare_pair(cls, &a, &b);
            if (xorshift32() & 1) {
                uint32_t t = a;
                a = b;
                b = t;
            }
            /* Each entry's result; the mismatch line gives the entry's index in the high
             * byte of "got" and "want" (7 for __unordsf2). */
            for (uint8_t k = 0; k < 8; k++) {
                int16_t got = k < 7 ? fast[k](a, b) : fast_unordsf2(a, b);
                int16_t want = k < 7 ? reference[k](a, b) : __unordsf2(a, b);
                if (got != want && mismatches++ < 8)
                    report_mismatch(a, b, (uint32_t)k << 24 | (uint16_t)got,
                                    (uint32_t)k << 24 | (uint16_t)want);
            }
        }
        report_class(names[cls], COUNT, mismatches);
    }
}

static uint8_t src[300], dst[300];

/* The board's memcpy and memset against byte loops: every count 0 ... 260 at three alignments
 * of each buffer, the bytes around the destination untouched and the destination returned. */
static void check_mem(void) {
    uint32_t tested = 0, copy_bad = 0, set_bad = 0;
    for (uint16_t n = 0; n <= 260; n++) {
        for (uint8_t off = 0; off < 3; off++) {
            for (uint16_t i = 0; i < sizeof src; i++) {
                src[i] = xorshift32();
                dst[i] = 0xA5;
            }
            uint8_t from = (off * 7) % 3, fill = xorshift32();
            int bad = fast_memcpy(dst + off, src + from, n) != dst + off;
            for (uint16_t i = 0; i < sizeof dst; i++)
                bad |= dst[i] != (i >= off && i < off + n ? src[i - off + from] : 0xA5);
            copy_bad += bad;
            for (uint16_t i = 0; i < sizeof dst; i++)
                dst[i] = 0xA5;
            bad = fast_memset(dst + off, fill | 0x100, n) != dst + off;
            for (uint16_t i = 0; i < sizeof dst; i++)
                bad |= dst[i] != (i >= off && i < off + n ? fill : 0xA5);
            set_bad += bad;
            tested++;
        }
    }
    report_class("mem-copy", tested, copy_bad);
    report_class("mem-set", tested, set_bad);
}

/* The low 32 bits of a·b by shifts and adds: the reference for the board's __mulsi3
 * (imul.s), which must not come from the compiler's own multiply. */
static uint32_t shift_add_product(uint32_t a, uint32_t b) {
    uint32_t p = 0;
    while (b) {
        if (b & 1)
            p += a;
        a <<= 1;
        b >>= 1;
    }
    return p;
}

/* One operand of the integer multiply's classes: any bits; a 16-bit value (the high half
 * zero, the case the routine takes a shorter path on); or the edges of the halves. */
static uint32_t int_operand(uint8_t cls) {
    static const uint32_t edges[] = {0, 1, 0xFFFF, 0x10000, 0x8000, 0xFFFF0000UL,
                                     0x7FFFFFFFUL, 0x80000000UL, 0xFFFFFFFFUL, 0x00FF00FFUL};
    uint32_t r = xorshift32();
    switch (cls) {
    case 0:
        return r;
    case 1:
        return r & 0xFFFF;
    case 2:
        return r & 1 ? r & 0xFFFF : r;
    default:
        return edges[r % (sizeof edges / sizeof edges[0])] ^ (r >> 28 & 1 ? r & 0xFF : 0);
    }
}

static void check_imul(void) {
    static const char *const names[] = {"imul-bits", "imul-16x16", "imul-mixed", "imul-edges"};
    for (uint8_t cls = 0; cls < 4; cls++) {
        uint32_t mismatches = 0;
        for (uint32_t i = 0; i < COUNT; i++) {
            uint32_t a = int_operand(cls), b = int_operand(cls);
            uint32_t got = fast_mulsi3(a, b), want = shift_add_product(a, b);
            if (got != want && mismatches++ < 8)
                report_mismatch(a, b, got, want);
        }
        report_class(names[cls], COUNT, mismatches);
    }
}

int main(void) {
    UBRR0H = 0;
    UBRR0L = 0;
    UCSR0B = _BV(TXEN0);
    static const char *const classes[] = {"bits", "normal", "edges", "close",
                                          "far", "ties", "zeros", "sparse"};
    for (uint8_t cls = 0; cls < 8; cls++) {
        char name[16] = "mul-";
        strcpy(name + 4, classes[cls]);
        check(name, MUL, fast_mulsf3, __mulsf3, cls, COUNT);
        strcpy(name, "add-");
        strcpy(name + 4, classes[cls]);
        check(name, ADD, fast_addsf3, __addsf3, cls, COUNT);
        strcpy(name, "sub-");
        strcpy(name + 4, classes[cls]);
        check(name, ADD, fast_subsf3, __subsf3, cls, COUNT);
    }
    check_compares();
    check_mem();
    check_imul();
    puts0("done\n");
    cli();
    sleep_cpu();
    for (;;) {
    }
}
