/* Forced into every DAQP source (-include): single-precision maths.  Without it 36 % of
 * the executed instructions on a Cortex-M4F were software double (sqrt, fabs, ...). */
#ifndef TSW_DAQP_FLOAT_H
#define TSW_DAQP_FLOAT_H
#include <math.h>
#include <stdlib.h>
#include "tsw_arena.h"
#define sqrt sqrtf
#define fabs fabsf
#define fmax fmaxf
#define fmin fminf
#define exp expf
#define log logf
#define pow powf
#define malloc tsw_malloc
#define calloc tsw_calloc
#define free tsw_free
#endif
