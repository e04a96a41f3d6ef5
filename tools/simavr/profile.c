/* Cycle profile of the compute part (timing pin PB5 high) and of the prediction after it
 * (prediction pin PB6 high) of an ATmega128 image under simavr.
 * Usage: profile FIRMWARE.elf FIRST LAST > stacks.txt
 * Profiles the periods FIRST..LAST (0-based count of timing-pin pulses) and prints one
 * "pc;pc;...;pc cycles" line per distinct call path: the byte addresses of the call sites
 * from the outermost frame inward, then the PC of the instruction that spent the cycles.
 * tools/simavr/profile.py turns them into per-function costs (inlined frames included,
 * via avr-addr2line -i). Calls are seen by decoding CALL/RCALL/ICALL/EICALL and RET, so
 * the shadow stack holds for code that returns normally (the firmware has no longjmp);
 * interrupts are charged under the path they interrupted (atmega128.h). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sim_avr.h"
#include "sim_elf.h"
#include "atmega128.h"
#include "avr_ioport.h"

#define MAX_DEPTH STACK_PATH_MAX

/* Either pin high; the periods begun (timing-pin rises): period `begun - 1` is under way. */
static int high, prediction_high;
static unsigned long begun;

static void on_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    if (value && !high)
        begun++;
    high = value != 0;
}

static void on_prediction_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    prediction_high = value != 0;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s FIRMWARE.elf FIRST LAST\n", argv[0]);
        return 2;
    }
    unsigned long first = strtoul(argv[2], NULL, 10), last = strtoul(argv[3], NULL, 10);
    elf_firmware_t fw;
    avr_t *avr = load_atmega128(argv[1], &fw);
    avr->log = 0;
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 5), on_pin, avr);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 6), on_prediction_pin,
                            avr);
    struct call_profile profile = {0};
    /* The shadow call stack and the prologue-split rule are atmega128.h's (stack_step); the
     * deepest point here is the profiled periods' own. */
    struct stack_track st = {0};
    st.min_sp = 0xFFFF;
    uint32_t pcs[MAX_DEPTH + 1];
    uint16_t min_sp = 0xFFFF;
    int startup = getenv("STARTUP") != NULL;
    uint32_t deepest[MAX_DEPTH + 1];
    uint16_t deepest_sp[MAX_DEPTH + 1];
    int deepest_n = 0;
    /* Until the period after LAST begins: LAST's prediction is done. */
    while (begun <= last + 1) {
        uint32_t pc = avr->pc;
        /* The frames open before this instruction: a CALL's cycles are its caller's. A push
         * writes sites[depth] and a pop only lowers depth, so sites[0..depth) stay valid. */
        int depth = st.depth;
        avr_cycle_count_t before = avr->cycle;
        int was_high = high || prediction_high;
        unsigned long period = begun - 1; /* wraps before the first: not profiled */
        int state = stack_step(avr, &st);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "firmware stopped (state %d)\n", state);
            break;
        }
        /* STARTUP=1: also the code before the first period (Firmware::new's stack). */
        if ((was_high && period >= first && period <= last) || (startup && begun == 0)) {
            profile_sample(&profile, st.sites, depth, pc, avr->cycle - before);
            memcpy(pcs, st.sites, depth * sizeof *pcs);
            pcs[depth] = pc;
            uint16_t sp = stack_pointer(avr);
            if (sp < min_sp && !st.sp_split) {
                min_sp = sp;
                memcpy(deepest, pcs, (depth + 1) * sizeof *pcs);
                memcpy(deepest_sp, st.sp_after, depth * sizeof *deepest_sp);
                deepest_sp[depth] = min_sp;
                deepest_n = depth + 1;
            }
        }
    }
    /* Each call site with the stack depth (bytes below RAMEND) right after its call. */
    fprintf(stderr, "deepest stack: SP 0x%x, %u bytes below RAMEND, call path", min_sp,
            avr->ramend - min_sp);
    for (int k = 0; k < deepest_n; k++)
        fprintf(stderr, " %x@%u", deepest[k], avr->ramend - deepest_sp[k]);
    fprintf(stderr, "\n");
    if (st.overflow)
        fprintf(stderr, "warning: call depth over %d\n", MAX_DEPTH);
    profile_print(&profile, stdout);
    return 0;
}
