/* MCU-in-the-loop for the ATmega128 image: simavr runs the firmware ELF, USART0 (the servo
 * bus) is bridged to `brail serve --pty --lockstep`, in lockstep with emulated time
 * (docs/firmware.md, MCU-in-the-loop).
 *
 *   mil [--telemetry FILE] [--cycles FILE] [--predictions FILE] [--max-seconds S]
 *       [--profile FIRST:LAST:FILE] FIRMWARE.elf SERVE-COMMAND
 *
 * SERVE-COMMAND (run with sh -c) must start `brail serve --pty --lockstep`: its first line
 * on standard output is the pty path. Each time the firmware drops the RS-485 driver enable
 * (PE2) after sending, the emulation is paused: the bytes go to the pty and a line
 * `burst N DE_NS T1..TN` (emulated start time of each byte) to serve; serve answers
 * `reply M T1..TM` with the reply bytes on the pty and the emulated time each is complete,
 * or `end`. The reply bytes are then raised into USART0's receiver at those emulated times.
 * So the firmware sees the same bytes at the same emulated cycles whatever the host's speed.
 *
 * Also: USART1 (telemetry) to FILE, and the cycles between the edges of the timing pin PB5
 * (the compute part of each period) one per line to the cycles FILE, with a summary line
 * "compute cycles: periods N min A median B max C" on standard output; the same for the
 * prediction pin PB6 (the prediction for the next period, after the SYNC_WRITE) to the
 * predictions FILE and "prediction cycles: ..."; how many replies
 * would have overrun the chip's receiver ("bus receive: ..."), the stack peak and the depth
 * at which the pin first rose ("period entry N bytes below RAMEND": where the image calls
 * `Firmware::period`), and the bus timeline ("bus timing: ..."): from each reply's last
 * byte to the next READ's first, and a period's READs from the first request to the last
 * reply. With --profile, the compute parts and predictions of periods FIRST..LAST (0-based)
 * as profile.c's call paths, to FILE (tools/simavr/profile.py): the product loop's periods
 * at the chip's own pace, which the synthetic image does not reach; with MIL_PROFILE_BUS set
 * in the environment, the parts outside them (the bus transactions, the telemetry); with
 * MIL_PROFILE_GAP as well, only the master's time from each reply's last byte to its next
 * instruction. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "atmega128.h"

/* 62.5 ns per cycle (atmega128.h). */
#define F_CPU ATMEGA128_HZ
/* simavr 1.6 times a received byte `cycles_per_byte` after it is raised, and counts a parity
 * bit in every frame (avr_uart.c, avr_uart_baud_write: start + 8 data + 1 + stop = 11 bits of
 * (UBRR + 1) * 8 cycles with U2X, UBRR = 1): 176 cycles. A byte is raised that long before
 * the emulated time serve says it is complete. */
#define RX_CYCLES_PER_BYTE (11 * 2 * 8)
#define MAX_BURST 256
#define MAX_REPLY 256

static avr_t *avr;
static FILE *to_serve, *from_serve;
static int pty = -1;
static int done;
static int trace; /* MIL_TRACE set: one line per bus turn on standard error */

static uint64_t ns_of(avr_cycle_count_t c) { return c * 1000000000ULL / F_CPU; }
static avr_cycle_count_t cycle_of(uint64_t ns) { return ns * F_CPU / 1000000000ULL; }

static void die(const char *what) {
    fprintf(stderr, "mil: %s%s%s\n", what, errno ? ": " : "", errno ? strerror(errno) : "");
    exit(1);
}

/* --- the bus: bytes out, DE, replies in ------------------------------------------------ */

static uint8_t burst[MAX_BURST];
static uint64_t burst_ns[MAX_BURST];
static int burst_len;

static uint8_t reply[MAX_REPLY];
static avr_cycle_count_t reply_at[MAX_REPLY]; /* cycle at which each byte is raised */
static int reply_len, reply_next;
static avr_irq_t *bus_rx;

static void on_bus_tx(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    if (burst_len < MAX_BURST) {
        burst[burst_len] = (uint8_t)value;
        burst_ns[burst_len] = ns_of(avr->cycle);
        burst_len++;
    } else {
        fprintf(stderr, "mil: a burst longer than %d bytes, rest dropped\n", MAX_BURST);
    }
}

/* USART0's receive FIFO in simavr (64 bytes) and the most reply bytes ever waiting in it
 * unread as the next one is raised. A byte is raised one simavr byte time before its stop
 * bit, so the previous one, raised 16 cycles less than that before, is still incomplete:
 * n waiting is n - 1 complete bytes. The ATmega128 holds 2 in UDR0's FIFO and a third in the
 * shift register, and sets DOR at the next start bit: more than 3 waiting is a data overrun
 * on the chip, which simavr's deep FIFO hides. */
static avr_uart_t *bus_uart;
static unsigned max_waiting, reply_waiting, replies, overrun_replies;
/* From a reply's last byte raised to the next DE rise: the master's own time between a
 * reply and its next instruction (MIL_PROFILE_GAP profiles it). */
static int in_gap;

/* The bus timeline of the loop (`bus timing` line; from the first SYNC_WRITE on, start-up's
 * traffic left out): from each reply's last stop bit to the next READ's first byte, and each
 * period's READs, from the first READ's first byte to the last reply's last stop bit before
 * the SYNC_WRITE (ns). */
#define MAX_TURNS 65536
static uint64_t gaps_ns[MAX_TURNS], spans_ns[MAX_TURNS];
static size_t n_gaps, n_spans;
static uint64_t last_reply_end_ns, reads_start_ns;
static int last_had_reply, in_reads, in_loop; /* in_loop: after the first SYNC_WRITE */

static void note_turn(const uint8_t *bytes, int n, uint64_t start_ns) {
    /* Instruction packet: FF FF ID LEN INSTRUCTION ... ([P1]); 0x02 READ, 0x83 SYNC_WRITE. */
    int code = n > 4 ? bytes[4] : -1;
    if (code == 0x02) {
        if (last_had_reply && in_reads && in_loop && n_gaps < MAX_TURNS)
            gaps_ns[n_gaps++] = start_ns - last_reply_end_ns;
        if (!in_reads)
            reads_start_ns = start_ns, in_reads = 1;
    } else if (code == 0x83) {
        if (in_reads && in_loop && n_spans < MAX_TURNS)
            spans_ns[n_spans++] = last_reply_end_ns - reads_start_ns;
        in_reads = 0, in_loop = 1;
    }
}

static int cmp_u64(const void *a, const void *b) {
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* min / median / max of `v` in µs, sorted in place. */
static void print_spread(const char *what, uint64_t *v, size_t n) {
    if (!n)
        return;
    qsort(v, n, sizeof *v, cmp_u64);
    printf("%s min %.1f median %.1f max %.1f µs over %zu", what, v[0] / 1e3, v[n / 2] / 1e3,
           v[n - 1] / 1e3, n);
}

static avr_cycle_count_t raise_reply(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)param, (void)when;
    while (reply_next < reply_len && reply_at[reply_next] <= a->cycle) {
        unsigned waiting = (unsigned)(bus_uart->input.write - bus_uart->input.read) &
                           (uart_fifo_fifo_size - 1);
        if (waiting > max_waiting)
            max_waiting = waiting;
        if (reply_next == 0)
            reply_waiting = 0;
        if (waiting > reply_waiting)
            reply_waiting = waiting;
        if (reply_next + 1 == reply_len) {
            replies++;
            overrun_replies += reply_waiting > 3;
            in_gap = 1;
        }
        avr_raise_irq(bus_rx, reply[reply_next++]);
    }
    return reply_next < reply_len ? reply_at[reply_next] : 0;
}

static avr_uart_t *find_uart(avr_t *a, char name) {
    for (avr_io_t *io = a->io_port; io; io = io->next)
        if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == name)
            return (avr_uart_t *)io;
    return NULL;
}

static void write_all(int fd, const uint8_t *b, size_t n) {
    while (n) {
        ssize_t k = write(fd, b, n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            die("writing to the pty");
        b += k, n -= (size_t)k;
    }
}

static void read_all(int fd, uint8_t *b, size_t n) {
    while (n) {
        ssize_t k = read(fd, b, n);
        if (k < 0 && (errno == EINTR || errno == EAGAIN))
            continue;
        if (k <= 0)
            die("reading the pty");
        b += k, n -= (size_t)k;
    }
}

/* One bus turn with serve, emulation paused. */
static void turn(void) {
    write_all(pty, burst, (size_t)burst_len);
    fprintf(to_serve, "burst %d %llu", burst_len, (unsigned long long)ns_of(avr->cycle));
    for (int i = 0; i < burst_len; i++)
        fprintf(to_serve, " %llu", (unsigned long long)burst_ns[i]);
    fputc('\n', to_serve);
    fflush(to_serve);
    int burst_sent = burst_len;
    uint64_t burst_start = burst_ns[0];
    note_turn(burst, burst_len, burst_start);
    burst_len = 0;

    static char line[16384];
    if (!fgets(line, sizeof line, from_serve))
        die("serve closed its output");
    if (!strncmp(line, "end", 3)) {
        done = 1;
        return;
    }
    char *p = line;
    if (strncmp(p, "reply ", 6))
        die("serve answered neither `reply` nor `end`");
    p += 6;
    int m = (int)strtol(p, &p, 10);
    if (m < 0 || m > MAX_REPLY)
        die("a reply longer than any status packet");
    if (reply_next < reply_len) {
        /* The master sent again before the last reply was in: the rest of it is lost. */
        fprintf(stderr, "mil: %d reply bytes cut off by the next instruction\n",
                reply_len - reply_next);
        avr_cycle_timer_cancel(avr, raise_reply, NULL);
    }
    read_all(pty, reply, (size_t)m);
    for (int i = 0; i < m; i++) {
        unsigned long long t = strtoull(p, &p, 10);
        avr_cycle_count_t c = cycle_of(t);
        reply_at[i] = c > RX_CYCLES_PER_BYTE ? c - RX_CYCLES_PER_BYTE : 0;
        last_reply_end_ns = t; /* the last byte's stop bit, from serve */
    }
    reply_len = m, reply_next = 0;
    last_had_reply = m > 0;
    if (trace)
        fprintf(stderr, "mil: %llu ns burst of %d from %llu, reply %d until %llu\n",
                (unsigned long long)ns_of(avr->cycle), burst_sent,
                (unsigned long long)burst_start, m, m ? (unsigned long long)ns_of(reply_at[m - 1]) : 0ULL);
    if (m)
        avr_cycle_timer_register(avr, reply_at[0] > avr->cycle ? reply_at[0] - avr->cycle : 1,
                                 raise_reply, NULL);
}

static void on_de(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    if (value)
        in_gap = 0;
    if (!value && burst_len && !done)
        turn();
}

/* --- telemetry and the timing pin ------------------------------------------------------ */

static FILE *telemetry;
static void on_telemetry(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    if (telemetry)
        fputc((int)(value & 0xFF), telemetry);
}

/* The timing pin's pulses (the compute parts) and the prediction pin's, and the periods
 * begun (timing-pin rises). */
static struct pulses compute, prediction;
static size_t begun;
/* SP at the timing pin's first rise: the depth from which the image calls
 * `Firmware::period_sending`. */
static uint16_t entry_sp;
static void on_timing_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    if (pulse_edge(&compute, value, avr->cycle)) {
        begun++;
        if (!entry_sp)
            entry_sp = stack_pointer(avr);
    }
}

static void on_prediction_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq, (void)param;
    pulse_edge(&prediction, value, avr->cycle);
}


/* One count a line to `path` (none without a path). */
static void write_pulses(const char *path, const struct pulses *p) {
    if (!path)
        return;
    FILE *f = fopen(path, "w");
    if (!f)
        die("opening a cycles file");
    for (size_t k = 0; k < p->count; k++)
        fprintf(f, "%llu\n", (unsigned long long)p->samples[k]);
    fclose(f);
}

/* "NAME cycles: periods N min A median B max C" (sorts the samples). */
static void print_pulses(const char *name, struct pulses *p) {
    if (!p->count)
        return;
    qsort(p->samples, p->count, sizeof *p->samples, cmp_u64); /* avr_cycle_count_t is a uint64_t */
    printf("%s cycles: periods %zu min %llu median %llu max %llu\n", name, p->count,
           (unsigned long long)p->samples[0], (unsigned long long)p->samples[p->count / 2],
           (unsigned long long)p->samples[p->count - 1]);
}

/* --- serve as a child: its stdin and stdout are ours ------------------------------------ */

static pid_t start_serve(const char *command) {
    int in[2], out[2];
    if (pipe(in) || pipe(out))
        die("pipe");
    pid_t pid = fork();
    if (pid < 0)
        die("fork");
    if (pid == 0) {
        dup2(in[0], 0);
        dup2(out[1], 1);
        close(in[0]), close(in[1]), close(out[0]), close(out[1]);
        execl("/bin/sh", "sh", "-c", command, (char *)NULL);
        _exit(127);
    }
    close(in[0]), close(out[1]);
    to_serve = fdopen(in[1], "w");
    from_serve = fdopen(out[0], "r");
    char path[4096];
    if (!fgets(path, sizeof path, from_serve))
        die("serve printed no pty path");
    path[strcspn(path, "\r\n")] = 0;
    pty = open(path, O_RDWR | O_NOCTTY);
    if (pty < 0)
        die("opening the pty serve printed");
    struct termios t;
    if (tcgetattr(pty, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(pty, TCSANOW, &t);
    }
    return pid;
}

int main(int argc, char **argv) {
    const char *telemetry_path = NULL, *cycles_path = NULL, *profile_path = NULL,
               *predictions_path = NULL;
    unsigned long profile_first = 0, profile_last = 0;
    double max_seconds = 60;
    int i = 1;
    for (; i + 1 < argc && !strncmp(argv[i], "--", 2); i += 2) {
        if (!strcmp(argv[i], "--telemetry"))
            telemetry_path = argv[i + 1];
        else if (!strcmp(argv[i], "--cycles"))
            cycles_path = argv[i + 1];
        else if (!strcmp(argv[i], "--predictions"))
            predictions_path = argv[i + 1];
        else if (!strcmp(argv[i], "--max-seconds"))
            max_seconds = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--profile")) {
            char *end;
            profile_first = strtoul(argv[i + 1], &end, 10);
            if (*end == ':')
                profile_last = strtoul(end + 1, &end, 10);
            if (*end != ':' || !end[1] || profile_last < profile_first) {
                fprintf(stderr, "mil: --profile FIRST:LAST:FILE, FIRST <= LAST\n");
                return 2;
            }
            profile_path = end + 1;
        } else
            break;
    }
    if (argc - i != 2) {
        fprintf(stderr, "usage: %s [--telemetry FILE] [--cycles FILE] [--predictions FILE] "
                        "[--max-seconds S] [--profile FIRST:LAST:FILE] FIRMWARE.elf "
                        "SERVE-COMMAND\n", argv[0]);
        return 2;
    }
    signal(SIGPIPE, SIG_IGN);
    trace = getenv("MIL_TRACE") != NULL;
    /* MIL_PROFILE_BUS: profile the rest of the periods instead (both pins low: the
     * SYNC_WRITE and telemetry of period N-1, the wait for the tick, the READs of period N). */
    int profile_bus = getenv("MIL_PROFILE_BUS") != NULL;
    /* MIL_PROFILE_GAP: only from each reply's last byte to the next DE rise (within those). */
    int profile_gap = getenv("MIL_PROFILE_GAP") != NULL;
    elf_firmware_t fw;
    avr = load_atmega128(argv[i], &fw);
    /* No host sleeps while the firmware polls, no console echo of the UARTs. */
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('1'), &flags);
    if (telemetry_path && !(telemetry = fopen(telemetry_path, "wb")))
        die("opening the telemetry file");

    pid_t serve = start_serve(argv[i + 1]);
    bus_rx = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    bus_uart = find_uart(avr, '0');
    if (!bus_uart)
        die("USART0 not found: the receive overrun count would be empty");
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_bus_tx, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('1'), UART_IRQ_OUTPUT),
                            on_telemetry, NULL);
    /* board.rs: PE2 = RS-485 transmit enable, PB5 = compute-time pin. */
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('E'), 2), on_de, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 5), on_timing_pin,
                            NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 6),
                            on_prediction_pin, NULL);

    avr_cycle_count_t limit = (avr_cycle_count_t)(max_seconds * F_CPU);
    int state = cpu_Running;
    struct stack_track st = {0};
    st.min_sp = 0xFFFF;
    struct call_profile profile = {0};
    while (!done && avr->cycle < limit) {
        /* Period `begun - 1` is under way (before the first, none: wraps past LAST). With
         * MIL_PROFILE_BUS, its time before the next timing-pin rise but outside both pins. */
        size_t period = begun - 1;
        int computing = compute.high || prediction.high;
        int profiled = profile_path && computing != profile_bus && period >= profile_first &&
                       period <= profile_last && (!profile_gap || in_gap);
        uint32_t pc = avr->pc;
        int depth = st.depth;
        avr_cycle_count_t before = avr->cycle;
        state = stack_step(avr, &st);
        if (profiled)
            profile_sample(&profile, st.sites, depth, pc, avr->cycle - before);
        if (state == cpu_Done || state == cpu_Crashed)
            break;
    }
    if (profile_path) {
        FILE *f = fopen(profile_path, "w");
        if (!f)
            die("opening the profile file");
        profile_print(&profile, f);
        fclose(f);
    }
    /* Static RAM from 0x100 (ATmega128 datasheet, data memory map), stack down from RAMEND. */
    long static_end = 0x100 + fw.datasize + fw.bsssize;
    printf("bus receive: at most %u reply bytes queued as the next arrived; %u of %u replies "
           "past the ATmega128's 2 + 1 (a data overrun on the chip)\n",
           max_waiting, overrun_replies, replies);
    printf("stack peak %u bytes at 0x%x, static RAM %ld bytes, margin %ld\n",
           avr->ramend - st.min_sp, st.peak_pc, static_end - 0x100,
           (long)st.min_sp - static_end);
    print_peak_path(avr, &st, stdout);
    printf("period entry %u bytes below RAMEND\n", avr->ramend - entry_sp);
    if (n_gaps) {
        print_spread("bus timing: reply to next READ", gaps_ns, n_gaps);
        print_spread("; a period's READs", spans_ns, n_spans);
        printf("\n");
    }
    fclose(to_serve); /* serve writes the summary on `end` or end of input */
    int status = 0;
    waitpid(serve, &status, 0);
    if (telemetry)
        fclose(telemetry);
    fprintf(stderr, "mil: %.3f s emulated (%llu cycles)\n", (double)avr->cycle / F_CPU,
            (unsigned long long)avr->cycle);
    write_pulses(cycles_path, &compute);
    write_pulses(predictions_path, &prediction);
    print_pulses("compute", &compute);
    print_pulses("prediction", &prediction);
    if (!done) {
        fprintf(stderr, "mil: the jump did not end (%s)\n",
                state == cpu_Crashed ? "firmware crashed"
                : state == cpu_Done  ? "firmware stopped"
                                     : "emulated time limit");
        return 1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}
