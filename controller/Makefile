# The crossing controller as a C99 library (controller.h): make -C controller
#   libcrossing.a   static library, for a real-time target's build
#   libcrossing.so  shared library, for the simulator's ctypes binding (simulation/c_controller.py)
#   bench           steps the controller over 1e6 instants of a plan file (make run-bench: Case 2)
# model.c is generated from src/decoupled_rrr/kernels/source.py (make model; committed, so that a
# target's build needs no Python). No -ffast-math and no FMA contraction: the library must give the
# Python controller's torques, operation for operation.
CC ?= cc
CFLAGS ?= -O2
CFLAGS += -std=c99 -Wall -Wextra -pedantic -ffp-contract=off -fno-math-errno -fPIC
PYTHON ?= python3
AR ?= ar

.PHONY: all model run-bench clean

all: libcrossing.a libcrossing.so bench

controller.o: controller.c controller.h model.c
	$(CC) $(CFLAGS) -c controller.c -o $@

libcrossing.a: controller.o
	$(AR) rcs $@ controller.o

# built under a temporary name, then renamed: a process that loads it never sees half a file
libcrossing.so: controller.c controller.h model.c
	$(CC) $(CFLAGS) -shared controller.c -o $@.tmp$$$$ -lm && mv -f $@.tmp$$$$ $@

bench: bench.c libcrossing.a
	$(CC) $(CFLAGS) -D_POSIX_C_SOURCE=199309L bench.c libcrossing.a -o $@ -lm

model:
	PYTHONPATH=../src $(PYTHON) generate.py model.c

# the paper's Case 2 at the default conditions, exported by the package, then benched
case2.plan:
	PYTHONPATH=../src $(PYTHON) export_plan.py --case2 --output $@

run-bench: bench case2.plan
	./bench case2.plan

clean:
	rm -f *.o libcrossing.a libcrossing.so bench case2.plan
