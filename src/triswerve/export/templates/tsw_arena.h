/* A static bump arena for DAQP's malloc/calloc/free (DAQP is compiled with
 * -Dmalloc=tsw_malloc -Dcalloc=tsw_calloc -Dfree=tsw_free).  tsw_step resets it before
 * every solve, so nothing is allocated from a heap and the memory is bounded by
 * TSW_ARENA_BYTES; an exhausted arena makes the solve fail (the step's fallback runs). */
#ifndef TSW_ARENA_H
#define TSW_ARENA_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

void *tsw_malloc(size_t size);
void *tsw_calloc(size_t count, size_t size);
void tsw_free(void *ptr);
void tsw_arena_reset(void);
int tsw_arena_failed(void);
uint32_t tsw_arena_peak(void);

#ifdef __cplusplus
}
#endif

#endif /* TSW_ARENA_H */
