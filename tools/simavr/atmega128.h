/* What cycles.c, profile.c and mil.c share: loading an ATmega128 image into simavr at the
 * board's 16 MHz, and its stack peak (step with `stack_step` instead of avr_run() and read
 * `min_sp`).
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
#endif /* BRAIL_SIMAVR_ATMEGA128_H */
