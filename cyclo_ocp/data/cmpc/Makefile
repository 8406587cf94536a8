# Builds libcmpc.so and libcmpc.a (written by cyclo_ocp's `mpc export`; CFLAGS e.g. -O2).
CC ?= cc
CFLAGS ?= -O2
QP_CFLAGS ?= -O3
DAQP_OBJ = $(patsubst %.c,%.o,$(wildcard daqp/src/*.c))
GEN_OBJ = $(patsubst %.c,%.o,$(wildcard cmpc_gen*.c))
OBJ = cmpc.o cmpc_qp.o $(GEN_OBJ) $(DAQP_OBJ)

all: libcmpc.so libcmpc.a

# DAQP's malloc/free are served from the library's fixed arena (cmpc_alloc.h)
# the QP solver (small) optimised whatever the generated code's flags
daqp/src/%.o: daqp/src/%.c
	$(CC) $(CFLAGS) $(QP_CFLAGS) -fPIC -Idaqp/include -include cmpc_alloc.h -c $< -o $@

cmpc.o: cmpc.c
	$(CC) $(CFLAGS) $(QP_CFLAGS) -fPIC -I. -Idaqp/include -c $< -o $@

cmpc_qp.o: cmpc_qp.c
	$(CC) $(CFLAGS) $(QP_CFLAGS) -fPIC -I. -Idaqp/include -include cmpc_alloc.h -c $< -o $@

%.o: %.c
	$(CC) $(CFLAGS) -fPIC -I. -Idaqp/include -c $< -o $@

libcmpc.so: $(OBJ)
	$(CC) -shared $(OBJ) -o $@ -lm

libcmpc.a: $(OBJ)
	ar rcs $@ $(OBJ)

example: example.c libcmpc.a
	$(CC) $(CFLAGS) -I. example.c libcmpc.a -lm -o $@

clean:
	rm -f $(OBJ) libcmpc.so libcmpc.a example
