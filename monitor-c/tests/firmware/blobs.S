/* The task files the firmware loads, linked into flash: TP2P_GOLDEN, TP2P_HOST and TP2P_LONG
 * are the paths (docs/example2.wfa, and the files scripts/embedded-check compiles with
 * `tp2p compile`). One section each, so a program keeps only the files it uses. */
    .global golden_wfa, golden_wfa_end, host_wfa, host_wfa_end, long_wfa, long_wfa_end

    .section .rodata.golden_wfa, "a"
    .p2align 2
golden_wfa:
    .incbin TP2P_GOLDEN
golden_wfa_end:

    .section .rodata.host_wfa, "a"
    .p2align 2
host_wfa:
    .incbin TP2P_HOST
host_wfa_end:

    .section .rodata.long_wfa, "a"
    .p2align 2
long_wfa:
    .incbin TP2P_LONG
long_wfa_end:

    .section .note.GNU-stack, "", %progbits
