/* QEMU mps2-an386 (`info mtree`): ZBT SSRAM1, 4 MiB at 0x0000_0000, where the vector table
   must be (it stands in for flash; QEMU loads the ELF into it); ZBT SSRAM2/3, 4 MiB at
   0x2000_0000, for data, bss and the stack. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
