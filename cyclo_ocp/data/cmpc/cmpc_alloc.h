/* Forced into every DAQP source (-include): DAQP's malloc/free go to the library's fixed
 * arena (cmpc.c), sized at export and reset before each QP, so nothing is allocated
 * after cmpc_init. */
#ifndef CMPC_ALLOC_H
#define CMPC_ALLOC_H
#include <stdlib.h>
void* cmpc_arena_alloc(size_t n);
void cmpc_arena_free(void* p);
void cmpc_arena_reset(void);
/* a warm start that DAQP refuses is retried cold (cmpc_qp.c): the arena starts again */
#define CMPC_QP_BEFORE_SOLVE() cmpc_arena_reset()
#define malloc(n) cmpc_arena_alloc(n)
#define free(p) cmpc_arena_free(p)
#endif
