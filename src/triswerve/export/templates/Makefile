# triswerve tracker step: a static library (and, for host tests, a shared one).
#   make                        host build: libtsw.a
#   make shared                 host build: libtsw.so (what the Python tests load)
#   make CC=arm-none-eabi-gcc ARCH="-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
#                               Cortex-M4F build: libtsw.a
CC ?= cc
AR ?= ar
ARCH ?=
OPT ?= -O3 -fassociative-math -fno-signed-zeros -fno-trapping-math
CFLAGS_COMMON = -std=c99 $(OPT) $(ARCH) -ffunction-sections -fdata-sections \
	-fno-math-errno -fsingle-precision-constant -DDAQP_SINGLE_PRECISION \
	-Idaqp/include -I.
DAQP_FLAGS = -include tsw_daqp_float.h -w
SRC_DAQP = $(wildcard daqp/src/*.c)
OBJ = tsw_step.o tsw_arena.o $(SRC_DAQP:.c=.o)

all: libtsw.a

tsw_step.o: tsw_step.c tsw_step.h tsw_config.h tsw_arena.h
	$(CC) $(CFLAGS_COMMON) $(CFLAGS) -Wall -Wextra -c $< -o $@

tsw_arena.o: tsw_arena.c tsw_arena.h tsw_config.h
	$(CC) $(CFLAGS_COMMON) $(CFLAGS) -Wall -Wextra -c $< -o $@

daqp/src/%.o: daqp/src/%.c tsw_daqp_float.h
	$(CC) $(CFLAGS_COMMON) $(CFLAGS) $(DAQP_FLAGS) -c $< -o $@

libtsw.a: $(OBJ)
	$(AR) rcs $@ $^

shared:
	$(MAKE) clean
	$(MAKE) CFLAGS="$(CFLAGS) -fPIC" libtsw.a
	$(CC) -shared -o libtsw.so -Wl,--whole-archive libtsw.a -Wl,--no-whole-archive -lm

clean:
	rm -f $(OBJ) libtsw.a libtsw.so

.PHONY: all shared clean
