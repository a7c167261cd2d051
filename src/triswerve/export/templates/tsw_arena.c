/* See tsw_arena.h. */
#include <string.h>

#include "tsw_arena.h"
#include "tsw_config.h"

static union {
    double align;
    unsigned char bytes[TSW_ARENA_BYTES];
} arena;
static size_t used;
static size_t peak;
static int failed;

void *tsw_malloc(size_t size) {
    size_t need = (size + 7u) & ~(size_t)7u;
    void *p;
    if (need > sizeof(arena.bytes) - used) {
        failed = 1;
        return NULL;
    }
    p = arena.bytes + used;
    used += need;
    if (used > peak) peak = used;
    return p;
}

void *tsw_calloc(size_t count, size_t size) {
    void *p;
    if (size != 0 && count > ((size_t)-1) / size) {
        failed = 1;
        return NULL;
    }
    p = tsw_malloc(count * size);
    if (p != NULL) memset(p, 0, count * size);
    return p;
}

void tsw_free(void *ptr) { (void)ptr; /* released all at once by tsw_arena_reset */ }

void tsw_arena_reset(void) {
    used = 0;
    peak = 0;
    failed = 0;
}

int tsw_arena_failed(void) { return failed; }

uint32_t tsw_arena_peak(void) { return (uint32_t)peak; }
