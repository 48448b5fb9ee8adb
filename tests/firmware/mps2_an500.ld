/* mps2_an500.ld — memory layout of the Arm MPS2 board with the AN500 (Cortex-M7) FPGA image as
 * QEMU models it (-M mps2-an500): 4 MiB ZBT SSRAM1 at 0x00000000 holds the vector table, code and
 * constant data (the "flash" of a microcontroller); 4 MiB ZBT SSRAM2/3 at 0x20000000 holds data,
 * bss and the stack. There is no heap: no .heap section and no `end` symbol, so an sbrk (and with
 * it malloc) cannot be linked. */
ENTRY(deltaest_reset_handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 32K;

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  /* Unwind tables some libgcc routines carry; nothing in the image unwinds. */
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_limit = .;
    . += STACK_SIZE;
    __stack_top = .;
  } > RAM
}
