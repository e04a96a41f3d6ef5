/* Counts ATmega128 cycles between the rising and falling edges of the firmware's timing pin
 * (PB5), as one would scope it on the board, and of its prediction pin (PB6: the work after
 * the commands, for the next period). Usage: cycles FIRMWARE.elf [PERIODS]
 * Prints one line per measured period ("cycles N", then "prediction N"), the stack peak
 * (lowest SP over the run, every instruction stepped) against the static RAM, the peak within
 * the periods' compute parts and predictions alone (either pin high: start-up excluded, for
 * images whose start-up differs from the product's) and the depth at which the timing pin
 * first rose (where the image calls `Firmware::period_sending`), firmware restarts (PC back
 * at 0: a stack overflow), and a summary line. scripts/cycles wraps it. With TELEMETRY=FILE
 * in the environment, the telemetry USART's bytes go to FILE (and not to stdout): two builds
 * that must compute the same are then compared byte for byte (docs/firmware.md §10). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sim_avr.h"
#include "sim_elf.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "atmega128.h"

/* The timing pin's pulses (the compute parts) and the prediction pin's. */
static struct pulses compute, prediction;
/* SP at the timing pin's first rise: the depth from which the image calls `Firmware::period`. */
static uint16_t entry_sp;
static unsigned long wanted;

static void on_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    avr_t *avr = param;
    (void)irq;
    if (pulse_edge(&compute, value, avr->cycle) && !entry_sp)
        entry_sp = stack_pointer(avr);
}

static void on_prediction_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    avr_t *avr = param;
    (void)irq;
    pulse_edge(&prediction, value, avr->cycle);
}

static void on_telemetry(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    fputc((int)(value & 0xFF), (FILE *)param);
}

static int cmp(const void *a, const void *b) {
    avr_cycle_count_t x = *(const avr_cycle_count_t *)a, y = *(const avr_cycle_count_t *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s FIRMWARE.elf [PERIODS]\n", argv[0]);
        return 2;
    }
    wanted = argc > 2 ? strtoul(argv[2], NULL, 10) : 100;
    elf_firmware_t fw;
    avr_t *avr = load_atmega128(argv[1], &fw);
    const char *telemetry_path = getenv("TELEMETRY");
    if (telemetry_path) {
        FILE *f = fopen(telemetry_path, "wb");
        if (!f) {
            fprintf(stderr, "cannot write %s\n", telemetry_path);
            return 1;
        }
        uint32_t flags = 0; /* no echo on stdout */
        avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('1'), &flags);
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('1'), UART_IRQ_OUTPUT),
                                on_telemetry, f);
    }
    int pin = getenv("TIMING_PIN") ? atoi(getenv("TIMING_PIN")) : 5;
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), pin), on_pin, avr);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 6), on_prediction_pin,
                            avr);
    avr_cycle_count_t limit = ATMEGA128_HZ * 600; /* ten emulated minutes at most */
    struct stack_track st = {0};
    st.min_sp = 0xFFFF;
    unsigned long restarts = 0;
    uint16_t period_min_sp = 0xFFFF;
    /* Until WANTED periods have ended, their predictions too. */
    while ((compute.count < wanted || prediction.count < compute.count) && avr->cycle < limit) {
        int state = stack_step(avr, &st);
        uint16_t sp = stack_pointer(avr);
        if ((compute.high || prediction.high) && !st.sp_split && sp < period_min_sp)
            period_min_sp = sp;
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "firmware stopped (state %d) after %zu periods\n", state, compute.count);
            break;
        }
        if (avr->pc == 0 && avr->cycle > 16) {
            restarts++;
            fprintf(stderr, "restart at period %zu (cycle %llu)\n", compute.count,
                    (unsigned long long)avr->cycle);
        }
    }
    size_t count = compute.count < wanted ? compute.count : wanted;
    avr_cycle_count_t *samples = compute.samples;
    for (size_t i = 0; i < count; i++) {
        printf("cycles %llu\n", (unsigned long long)samples[i]);
        if (i < prediction.count)
            printf("prediction %llu\n", (unsigned long long)prediction.samples[i]);
    }
    if (!count)
        return 1;
    qsort(samples, count, sizeof *samples, cmp);
    /* Static RAM starts at 0x100 (ATmega128 datasheet, SRAM data memory map); the stack grows
     * down from RAMEND. A negative margin means the stack ran into .data/.bss. */
    long static_end = 0x100 + fw.datasize + fw.bsssize;
    printf("stack peak %u bytes (SP 0x%x), static RAM %ld bytes, total %ld of %u, margin %ld, "
           "restarts %lu\n",
           avr->ramend - st.min_sp, st.min_sp, static_end - 0x100,
           static_end - 0x100 + avr->ramend - st.min_sp, avr->ramend - 0xFF,
           (long)st.min_sp - static_end, restarts);
    print_peak_path(avr, &st, stdout);
    printf("period stack peak %u bytes (SP 0x%x), margin %ld\n", avr->ramend - period_min_sp,
           period_min_sp, (long)period_min_sp - static_end);
    printf("period entry %u bytes below RAMEND\n", avr->ramend - entry_sp);
    printf("periods %zu min %llu median %llu max %llu\n", count, (unsigned long long)samples[0],
           (unsigned long long)samples[count / 2], (unsigned long long)samples[count - 1]);
    return 0;
}
