/* Emulator harness: runs tsw_step on a recorded closed-loop segment (segment.h), times
 * each call with SysTick (under QEMU -icount the CPU clock is virtual and exact), and
 * writes one line per step through semihosting: step, ticks, status, np, iterations,
 * then the float bits of the speeds and angles in hex. */
#include <stdint.h>
#include <string.h>

#include "segment.h"
#include "tsw_step.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static tsw_workspace ws;
static tsw_window win;
static tsw_output out;
static char line[256];

static int semihost(int op, const void *arg) {
    register int r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void semihost_exit(int code) {
    /* SYS_EXIT (AArch32: the reason in r1): ApplicationExit is exit status 0 in QEMU,
     * RunTimeErrorUnknown 1 */
    semihost(0x18, (const void *)(code == 0 ? 0x20026u : 0x20023u));
}

static char *put_hex(char *p, uint32_t v) {
    int i;
    for (i = 7; i >= 0; i--) *p++ = "0123456789abcdef"[(v >> (4 * i)) & 0xFu];
    *p++ = ' ';
    return p;
}

static char *put_float(char *p, float f) {
    uint32_t v;
    memcpy(&v, &f, 4);
    return put_hex(p, v);
}

static uint32_t ticks(void) { return SYST_CVR; }

/* tsw_step's phase probes (built with -DTSW_PROFILE): 0 before condensing, 1 after it,
 * 2 after the limit rows, 3 after the solves, 4 after the guard and module logic. */
static uint32_t probe[5];
void tsw_probe(int phase) { probe[phase] = ticks(); }

/* Stack high-water mark: the start-up leaves the stack painted (see paint_stack). */
extern uint32_t _sstack, _estack;
static void paint_stack(void) {
    uint32_t *p = &_sstack;
    uint32_t here;
    while (p < &here - 16) *p++ = 0xDEADBEEFu;
}
static uint32_t stack_used(void) {
    uint32_t *p = &_sstack;
    while (p < &_estack && *p == 0xDEADBEEFu) p++;
    return (uint32_t)((&_estack - p) * 4);
}

int main(void) {
    uint32_t i, j, t0, t1, cal;
    paint_stack();
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* enabled, processor clock */
    /* calibration: a loop of 2 instructions per turn, 100000 turns */
    t0 = ticks();
    __asm volatile("mov r2, %0\n1:\n\tsubs r2, r2, #1\n\tbne 1b" ::"r"(100000u) : "r2", "cc");
    t1 = ticks();
    cal = (t0 - t1) & 0xFFFFFFu;
    {
        char *p = put_hex(line, cal);
        p = put_hex(p, (uint32_t)sizeof(tsw_workspace));
        p = put_hex(p, tsw_arena_bytes());
        *p++ = '\n';
        *p = 0;
        semihost(0x04, line);
    }
    tsw_reset(&ws, seg_ref_state0, seg_ref_control0, seg_pose0, 0, 0, 0);
#ifdef TSW_WARM_UP
    memcpy(&win, &seg_windows[0], sizeof(tsw_window));
    tsw_warm_up(&ws, seg_k[0], &win, &seg_poses[0]);
#endif
    for (i = 0; i < SEG_STEPS; i++) {
        char *p = line;
        memcpy(&win, &seg_windows[i * (sizeof(tsw_window) / 4)], sizeof(tsw_window));
        t0 = ticks();
        for (j = 0; j < 5; j++) probe[j] = t0;
        tsw_step(&ws, seg_k[i], &win, &seg_poses[3 * i], &out);
        t1 = ticks();
        p = put_hex(p, i);
        p = put_hex(p, (t0 - t1) & 0xFFFFFFu);
        p = put_hex(p, (t0 - probe[0]) & 0xFFFFFFu);
        for (j = 0; j < 4; j++) p = put_hex(p, (probe[j] - probe[j + 1]) & 0xFFFFFFu);
        p = put_hex(p, (uint32_t)out.status);
        p = put_hex(p, (uint32_t)out.np);
        p = put_hex(p, (uint32_t)out.iterations);
        for (j = 0; j < TSW_N_MODULES; j++) p = put_float(p, out.speeds[j]);
        for (j = 0; j < TSW_N_MODULES; j++) p = put_float(p, out.angles[j]);
        *p++ = '\n';
        *p = 0;
        semihost(0x04, line);
    }
    {
        char *p = put_hex(line, tsw_arena_peak_bytes(&ws));
        p = put_hex(p, stack_used());
        *p++ = '\n';
        *p = 0;
        semihost(0x04, line);
    }
    return 0;
}
