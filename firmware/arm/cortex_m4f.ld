/* Memory budget of a typical Cortex-M4F part (STM32F405-like): 1 MiB flash, 128 KiB SRAM, with the
   flash at 0x0 (where the STM32 aliases it at boot and where QEMU's mps2-an386 has its code memory).
   Only what the firmware image needs: vector table, code, read-only data, initialised data
   (copied from flash at reset), zeroed data, and the stack from the end of .bss to the top of RAM
   (painted at reset to measure its high-water mark). No heap. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 1023K
  KEYPAGE (r) : ORIGIN = 0x000FFC00, LENGTH = 1K  /* the robot's key (.robot_key), written at flashing */
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

ENTRY(Reset_Handler)
_estack = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH

  .robot_key : { KEEP(*(.robot_key)) } > KEYPAGE

  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx : { __exidx_start = .; *(.ARM.exidx* .gnu.linkonce.armexidx.*) __exidx_end = .; } > FLASH

  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  _sidata = LOADADDR(.data);
  .data :
  {
    . = ALIGN(4);
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  /* Where a heap would start: defined so that an accidental malloc links and is then reported by
     the symbol check (firmware_size.py --check-symbols) instead of failing with a cryptic error. */
  end = .;
  _end = .;
  _sstack = ALIGN(8);
}
