#include <stdio.h>
#include <string.h>
#include "tp2p_monitor.h"

int main(void) {
    static uint8_t file[4096]; /* a task file from `tp2p compile`; in firmware a const array */
    FILE *f = fopen("docs/example2.wfa", "rb");
    size_t len = f ? fread(file, 1, sizeof file, f) : 0;
    tp2p_task task; tp2p_monitor monitor; tp2p_shaper shaper; /* caller-owned, no malloc */
    tp2p_status status = tp2p_task_load(&task, file, len);
    if (status != TP2P_OK) return fprintf(stderr, "task file: %s\n", tp2p_status_str(status)), 2;
    tp2p_monitor_init(&monitor, &task);
    tp2p_shaper_paper(&shaper, 1.0, 0.1); /* Def. 4.7: +r_p on progress, -r_c off-task */
    const char *names[] = {"pickup_box", "pickup_box", "open_door"};
    for (int i = 0; i < 3; i++) {
        uint16_t event = TP2P_OTHER; /* a name the task does not know is off-task */
        tp2p_step step;
        tp2p_task_event(&task, names[i], strlen(names[i]), &event);
        tp2p_monitor_step(&monitor, event, &step);
        tp2p_reward r = tp2p_shaper_reward(&shaper, 0.0, &step, tp2p_monitor_len(&monitor),
                                           TP2P_EPISODE_RUNNING);
        printf("%s: progress %u/%u, reward %+.1f\n", names[i], tp2p_monitor_progress(&monitor),
               tp2p_monitor_len(&monitor), r.env + r.shaping);
    }
    printf("score %.6f\n", tp2p_monitor_score(&monitor)); /* the paper's f(w) = 1.171875 */
    return 0;
}
