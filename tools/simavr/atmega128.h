/* What cycles.c, profile.c and mil.c share: loading an ATmega128 image into simavr at the
 * board's 16 MHz, its stack peak (step with `stack_step` instead of avr_run() and read
 * `min_sp`), and a cycle profile by call path (`profile_sample`, `profile_print`).
 *
 * A frame prologue writes SPH, then SREG, then SPL (with interrupts off): in between SP is off
 * by 256 when the frame crosses a 256-byte boundary. Those transient values are not stack use
 * and are skipped (OUT to SPH 0x3e / SPL 0x3d, AVR instruction set manual, OUT). */
#ifndef BRAIL_SIMAVR_ATMEGA128_H
#define BRAIL_SIMAVR_ATMEGA128_H
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sim_avr.h"
#include "sim_elf.h"

/* The CM-5's crystal (boards/atmega128/src/board.rs). */
#define ATMEGA128_HZ 16000000ULL

/* The image at `path` in a fresh atmega128 core at 16 MHz; `fw` keeps its section sizes.
 * Exits with status 1 and a message when either cannot be had. */
static inline avr_t *load_atmega128(const char *path, elf_firmware_t *fw) {
    memset(fw, 0, sizeof *fw);
    if (elf_read_firmware(path, fw) != 0) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(1);
    }
    avr_t *avr = avr_make_mcu_by_name("atmega128");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega128 core\n");
        exit(1);
    }
    avr_init(avr);
    avr->frequency = ATMEGA128_HZ;
    avr_load_firmware(avr, fw);
    return avr;
}

/* A pin's pulses: the cycles from each rise to the fall after it, kept in a growing array.
 * The firmware's timing pin (PB5: the compute part) and prediction pin (PB6: the work after
 * the SYNC_WRITE) each have one (boards/atmega128/src/board.rs). */
struct pulses {
    avr_cycle_count_t rise, *samples;
    size_t count, capacity;
    int high;
};

/* One notification of the pin at `now`: 1 when it rose, else 0. Exits when out of memory. */
static inline int pulse_edge(struct pulses *p, uint32_t value, avr_cycle_count_t now) {
    if (value && !p->high) {
        p->rise = now;
        p->high = 1;
        return 1;
    }
    if (!value && p->high) {
        p->high = 0;
        if (p->count == p->capacity) {
            p->capacity = p->capacity ? 2 * p->capacity : 1024;
            p->samples = realloc(p->samples, p->capacity * sizeof *p->samples);
            if (!p->samples) {
                fprintf(stderr, "out of memory\n");
                exit(1);
            }
        }
        p->samples[p->count++] = now - p->rise;
    }
    return 0;
}

static inline uint16_t opcode(avr_t *avr, uint32_t pc) { return avr->flash[pc] | avr->flash[pc + 1] << 8; }
static inline int writes_sph(uint16_t op) { return (op & 0xFE0F) == 0xBE0E; }
static inline int writes_spl(uint16_t op) { return (op & 0xFE0F) == 0xBE0D; }

/* CALL, RCALL, ICALL, EICALL (AVR instruction set manual). */
static inline int is_call(uint16_t op) {
    return (op & 0xFE0E) == 0x940E || (op & 0xF000) == 0xD000 || op == 0x9509 || op == 0x9519;
}
/* RET, RETI. */
static inline int is_return(uint16_t op) { return op == 0x9508 || op == 0x9518; }

#define STACK_PATH_MAX 64

struct stack_track {
    uint16_t min_sp;
    int sp_split;
    /* Address (bytes) of the instruction that reached the peak. */
    uint32_t peak_pc;
    /* The call sites (byte addresses, as avr->pc) open now, with SP after each call; and those open at
     * the peak (a shadow stack from CALL/RET: it holds for code that returns normally). */
    int depth;
    uint32_t sites[STACK_PATH_MAX];
    uint16_t sp_after[STACK_PATH_MAX];
    int peak_depth;
    uint32_t peak_sites[STACK_PATH_MAX];
    uint16_t peak_sp_after[STACK_PATH_MAX];
    /* A call found the shadow stack full (deeper than STACK_PATH_MAX). */
    int overflow;
};

static inline uint16_t stack_pointer(avr_t *avr) { return avr->data[R_SPL] | avr->data[R_SPH] << 8; }

/* Runs one avr_run() step, keeping the lowest SP outside prologue splits and the call path
 * that reached it. Zero-initialise the struct and set min_sp = 0xFFFF before the first step. */
static inline int stack_step(avr_t *avr, struct stack_track *t) {
    uint32_t pc = avr->pc;
    uint16_t op = opcode(avr, pc);
    int state = avr_run(avr);
    if (writes_sph(op))
        t->sp_split = 1;
    else if (writes_spl(op))
        t->sp_split = 0;
    uint16_t sp = stack_pointer(avr);
    if (is_call(op)) {
        if (t->depth < STACK_PATH_MAX) {
            t->sites[t->depth] = pc;
            t->sp_after[t->depth++] = sp;
        } else {
            t->overflow = 1;
        }
    } else if (is_return(op)) {
        while (t->depth && t->sp_after[t->depth - 1] < sp)
            t->depth--;
    }
    if (sp < t->min_sp && !t->sp_split) {
        t->min_sp = sp;
        t->peak_pc = avr->pc;
        t->peak_depth = t->depth;
        memcpy(t->peak_sites, t->sites, t->depth * sizeof *t->sites);
        memcpy(t->peak_sp_after, t->sp_after, t->depth * sizeof *t->sp_after);
    }
    return state;
}

/* The call path at the peak: the call sites (for avr-addr2line) and the
 * stack depth below RAMEND after each call. */
static inline void print_peak_path(avr_t *avr, const struct stack_track *t, FILE *out) {
    fprintf(out, "peak path");
    for (int i = 0; i < t->peak_depth; i++)
        fprintf(out, " %x@%u", t->peak_sites[i], avr->ramend - t->peak_sp_after[i]);
    fprintf(out, " %x@%u\n", t->peak_pc, avr->ramend - t->min_sp);
}

/* A cycle profile by call path: the cycles of each step charged to the call sites open
 * before it (a CALL's cycles are its caller's) and the PC that spent them. An interrupt
 * enters without a CALL and its RETI returns to the SP it interrupted, which pops nothing: its
 * cycles are charged under the interrupted path, at its own PCs. Printed as one
 * "pc;pc;...;pc cycles" line per path, outermost first (tools/simavr/profile.py). */
#define PROFILE_TABLE_BITS 20

struct profile_entry {
    int depth; /* 0 = empty slot */
    uint32_t pcs[STACK_PATH_MAX + 1];
    unsigned long long cycles;
};

/* Zero-initialise; the table is allocated at the first sample. */
struct call_profile {
    struct profile_entry *table;
};

static inline uint64_t profile_hash(const uint32_t *pcs, int n) {
    uint64_t h = 1469598103934665603ULL;
    for (int i = 0; i < n; i++)
        h = (h ^ pcs[i]) * 1099511628211ULL;
    return h;
}

/* Adds a step's cycles: the call sites open before it (`sites[0..depth)`) and its PC. */
static inline void profile_sample(struct call_profile *p, const uint32_t *sites, int depth,
                                  uint32_t pc, unsigned long long cycles) {
    if (!p->table && !(p->table = calloc(1u << PROFILE_TABLE_BITS, sizeof *p->table))) {
        fprintf(stderr, "out of memory for the profile\n");
        exit(1);
    }
    uint32_t pcs[STACK_PATH_MAX + 1];
    memcpy(pcs, sites, depth * sizeof *pcs);
    pcs[depth] = pc;
    int n = depth + 1;
    uint64_t mask = (1u << PROFILE_TABLE_BITS) - 1;
    for (uint64_t i = profile_hash(pcs, n) & mask;; i = (i + 1) & mask) {
        struct profile_entry *e = &p->table[i];
        if (!e->depth) {
            e->depth = n;
            memcpy(e->pcs, pcs, n * sizeof *pcs);
        } else if (e->depth != n || memcmp(e->pcs, pcs, n * sizeof *pcs)) {
            continue;
        }
        e->cycles += cycles;
        return;
    }
}

static inline void profile_print(const struct call_profile *p, FILE *out) {
    for (unsigned long i = 0; p->table && i < 1u << PROFILE_TABLE_BITS; i++) {
        const struct profile_entry *e = &p->table[i];
        if (!e->depth)
            continue;
        for (int k = 0; k < e->depth; k++)
            fprintf(out, k ? ";%x" : "%x", e->pcs[k]);
        fprintf(out, " %llu\n", e->cycles);
    }
}
#endif /* BRAIL_SIMAVR_ATMEGA128_H */
