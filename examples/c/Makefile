# Builds the C example against the static library and compares its S1 run with the Rust one.
#   make -C examples/c check        (needs `cargo build -p gantry-ffi --release` first)
ROOT    := $(abspath ../..)
TARGET  ?= $(ROOT)/target/release
CC      := gcc
CFLAGS  ?= -O2 -std=c11 -Wall -Wextra -Werror -pedantic
DURATION ?= 20

s1_arscr: s1_arscr.c $(ROOT)/crates/gantry-ffi/include/gantry.h $(TARGET)/libgantry_ffi.a
	$(CC) $(CFLAGS) -I$(ROOT)/crates/gantry-ffi/include -o $@ s1_arscr.c \
	    $(TARGET)/libgantry_ffi.a -lm -lpthread -ldl

check: s1_arscr
	./s1_arscr $(DURATION) > $(ROOT)/target/c-s1.txt
	cd $(ROOT) && cargo run -q -p gantry-ffi --release --example s1_reference -- $(DURATION) \
	    > target/rust-s1.txt
	cmp $(ROOT)/target/c-s1.txt $(ROOT)/target/rust-s1.txt
	@echo "C ABI S1 ARSCR run: bit-identical to the Rust run ($$(wc -l < $(ROOT)/target/c-s1.txt) samples)"

clean:
	rm -f s1_arscr

.PHONY: check clean
