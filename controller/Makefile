# The crossing controller as a C99 library (controller.h): make -C controller
#   libcrossing.a   static library, for a real-time target's build
#   libcrossing.so  shared library, for the simulator's ctypes binding (simulation/c_controller.py)
#   bench           steps the controller over 1e6 instants of a plan file (make run-bench: Case 2;
#                   make run-bench-lqr: its LQR)
# The model is the package's generated C kernel (KERNELS: src/decoupled_rrr/kernels/c, from
# kernels/source.py by kernels/codegen.py); model.c (circle_intersection, multipliers) is generated
# from the same source by generate.py (make model). Both are committed: a target's build needs no Python. No -ffast-math and no FMA contraction: the library must give the
# Python controller's torques, operation for operation.
CC ?= cc
CFLAGS ?= -O2
CFLAGS += -std=c99 -Wall -Wextra -pedantic -Wno-unused-parameter -ffp-contract=off -fno-math-errno -fPIC -I$(KERNELS)
PYTHON ?= python3
KERNELS ?= ../src/decoupled_rrr/kernels/c
DEPS = controller.c controller.h model.c $(KERNELS)/drr_kernels.c $(KERNELS)/drr_generated.c $(KERNELS)/drr_source.h
AR ?= ar

.PHONY: all model run-bench run-bench-lqr clean

all: libcrossing.a libcrossing.so bench

controller.o: $(DEPS)
	$(CC) $(CFLAGS) -c controller.c -o $@

libcrossing.a: controller.o
	$(AR) rcs $@ controller.o

# built under a temporary name, then renamed: a process that loads it never sees half a file
# -Bsymbolic: the library's calls to its own kernels stay its own (the package's extension has the same names)
libcrossing.so: $(DEPS)
	$(CC) $(CFLAGS) -shared -Wl,-Bsymbolic controller.c -o $@.tmp$$$$ -lm && mv -f $@.tmp$$$$ $@

bench: bench.c libcrossing.a
	$(CC) $(CFLAGS) -D_POSIX_C_SOURCE=199309L bench.c libcrossing.a -o $@ -lm

model:
	PYTHONPATH=../src $(PYTHON) generate.py model.c

# the paper's Case 2 at the default conditions, exported by the package, then benched
case2.plan:
	PYTHONPATH=../src $(PYTHON) export_plan.py --case2 --output $@

run-bench: bench case2.plan
	./bench case2.plan

# the same plan and conditions, its time-varying LQR (issue 25): rows of CROSSING_LQR_ROW
case2-lqr.plan:
	PYTHONPATH=../src $(PYTHON) export_plan.py --case2 --kind lqr --output $@

run-bench-lqr: bench case2-lqr.plan
	./bench case2-lqr.plan

clean:
	rm -f *.o libcrossing.a libcrossing.so bench case2.plan case2-lqr.plan
