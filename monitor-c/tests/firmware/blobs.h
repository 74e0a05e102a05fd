/* The task files in flash (blobs.S). */
#ifndef TP2P_FW_BLOBS_H
#define TP2P_FW_BLOBS_H
#include <stddef.h>
#include <stdint.h>
extern const uint8_t golden_wfa[], golden_wfa_end[], host_wfa[], host_wfa_end[];
extern const uint8_t long_wfa[], long_wfa_end[];
#define BLOB_LEN(name) ((size_t)(name##_end - name))
#endif
