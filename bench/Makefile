# Makefile: builds the bare-C Ipopt benchmark baseline into <repo>/target/bench/baseline.
# Use from the repo root:  make -C bench   (or: make -f bench/Makefile)
# `make -C bench static` also builds target/bench/baseline-static: the same program with Ipopt,
# MUMPS and the GCC runtimes linked from their static archives (as plan's default build does;
# build.rs); LAPACK, BLAS and Scotch stay shared (Debian ships no static archives for them here).
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
CC ?= cc
CFLAGS ?= -O2 -Wall -Wextra
MA := /usr/lib/x86_64-linux-gnu
STATIC_LIBS := /usr/lib/libipopt.a $(MA)/libdmumps_seq.a $(MA)/libmumps_common_seq.a \
	$(MA)/libpord_seq.a $(MA)/libmpiseq_seq.a \
	-l:libesmumps-7.0.so -l:libscotch-7.0.so -l:libscotcherr-7.0.so -l:liblapack.so.3 -l:libblas.so.3 \
	-Wl,-Bstatic -lgfortran -lquadmath -lstdc++ -Wl,-Bdynamic -lm -ldl

$(ROOT)/target/bench/baseline: $(ROOT)/bench/baseline.c
	mkdir -p $(ROOT)/target/bench
	$(CC) $(CFLAGS) -I/usr/include/coin $< -o $@ -lipopt -lm

.PHONY: static clean
static: $(ROOT)/target/bench/baseline-static

$(ROOT)/target/bench/baseline-static: $(ROOT)/bench/baseline.c
	mkdir -p $(ROOT)/target/bench
	$(CC) $(CFLAGS) -I/usr/include/coin $< -o $@ $(STATIC_LIBS)

clean:
	rm -f $(ROOT)/target/bench/baseline $(ROOT)/target/bench/baseline-static
