/* The counter's emulated part: 256 KiB of flash, 64 KiB of RAM (the kernels'
 * inputs live in RAM; a real unit needs far less). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 256K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 64K
}
SECTIONS
{
    .text : { KEEP(*(.vectors)) *(.text*) *(.rodata*) } > FLASH
    .data : { *(.data*) } > RAM AT > FLASH
    .bss  : { *(.bss*) *(COMMON) } > RAM
    end = .;
    _stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
