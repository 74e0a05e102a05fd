/* See harness.h. */
#include "harness.h"

extern uint32_t __data_start, __data_end, __data_load, __bss_start, __bss_end, __stack_top;
int main(void);

/* ---- semihosting (ARM DUI 0471: SYS_OPEN 0x01, SYS_WRITE 0x05, SYS_EXIT 0x18) ---- */

static uint32_t semihost(uint32_t op, const void *arg) {
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* The host's stdout: ":tt" opened for writing (as cortex-m-semihosting does). */
static uint32_t host_stdout(void) {
    static uint32_t handle;
    static int opened;
    if (!opened) {
        const uint32_t args[3] = {(uint32_t)(uintptr_t)":tt", 4 /* "w" */, 3 /* strlen(":tt") */};
        handle = semihost(0x01, args);
        opened = 1;
    }
    return handle;
}

void put_str(const char *s) {
    uint32_t args[3];
    const char *end = s;
    while (*end) end++;
    args[0] = host_stdout();
    args[1] = (uint32_t)(uintptr_t)s;
    args[2] = (uint32_t)(end - s);
    semihost(0x05, args);
}

void put_uint(uint32_t v) {
    char buf[11];
    int i = 10;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + v % 10);
        v /= 10;
    } while (v && i > 0);
    put_str(&buf[i]);
}

void exit_qemu(int ok) {
    /* ADP_Stopped_ApplicationExit (exit status 0), or ADP_Stopped_RunTimeErrorUnknown (1). */
    semihost(0x18, (const void *)(uintptr_t)(ok ? 0x20026u : 0x20023u));
    for (;;) __asm__ volatile("wfi");
}

/* The C library's abort(), which the static library's panic handler calls: fail the run. */
void abort(void) {
    put_str("ABORT\n");
    exit_qemu(0);
}

/* ---- startup ---- */

void reset_handler(void) __attribute__((noreturn));
void reset_handler(void) {
    uint32_t *src = &__data_load, *dst = &__data_start;
    while (dst < &__data_end) *dst++ = *src++;
    for (dst = &__bss_start; dst < &__bss_end;) *dst++ = 0;
#if defined(__ARM_FP)
    /* Enable CP10/CP11 (the FPU) before any floating-point instruction. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb");
#endif
    exit_qemu(main() == 0);
}

static void fault_handler(void) {
    put_str("HARDFAULT\n");
    exit_qemu(0);
}

/* Initial stack pointer, reset, NMI, HardFault (the rest are not used). */
__attribute__((section(".vectors"), used)) static const void *const vectors[4] = {
    &__stack_top, (const void *)reset_handler, (const void *)fault_handler,
    (const void *)fault_handler};

/* ---- instruction counting ---- */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

uint32_t counter_insns(const counter *c, uint32_t t0, uint32_t t1) {
    uint64_t ticks = (t0 - t1) & 0x00FFFFFFu; /* counts down from 0xFF_FFFF and wraps */
    return (uint32_t)(ticks * c->cal_insns / (c->cal_ticks ? c->cal_ticks : 1));
}

void counter_start(counter *c) {
    uint32_t n = 1u << 16, t0;
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 0x5; /* enable, core clock, no interrupt */
    t0 = counter_now();
    /* 2 instructions per iteration (subs, bne): 2^17 instructions in all. */
#if defined(__thumb2__)
    __asm__ volatile("1: subs %0, #1\n\tbne 1b" : "+l"(n) : : "cc");
#else /* GCC writes Thumb-1 code in the divided syntax */
    __asm__ volatile(".syntax unified\n1: subs %0, #1\n\tbne 1b\n\t.syntax divided"
                     : "+l"(n)
                     :
                     : "cc");
#endif
    c->cal_ticks = (t0 - counter_now()) & 0x00FFFFFFu;
    c->cal_insns = 2u << 16;
}

uint32_t counter_per_tick_x100(const counter *c) {
    return c->cal_ticks ? c->cal_insns * 100u / c->cal_ticks : 0;
}

void report_per_event(const char *name, uint32_t total, uint32_t base, uint32_t events) {
    uint32_t diff = total > base ? total - base : 0;
    uint64_t per = ((uint64_t)diff * 100u + events / 2) / events;
    put_str("FOOTPRINT ");
    put_str(name);
    put_str("=");
    put_uint((uint32_t)per);
    put_str("\n");
}

/* ---- stack painting ---- */

#define PAINT 0xA5A55A5Au

__attribute__((noinline)) uint32_t stack_peak(uint32_t (*f)(void), uint32_t *result) {
    uint32_t sp, *p, *top, *lowest;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    /* Leave 16 bytes below SP for this function's own spills while calling f. */
    top = (uint32_t *)((sp - 16) & ~3u);
    for (p = &__bss_end; p < top; p++) *(volatile uint32_t *)p = PAINT;
    *result = f();
    lowest = top;
    for (p = &__bss_end; p < top; p++) {
        if (*(volatile uint32_t *)p != PAINT) {
            lowest = p;
            break;
        }
    }
    return sp - (uint32_t)(uintptr_t)lowest;
}
