/* QEMU `mps2-an386` (Cortex-M4F): FLASH at 0x00000000, RAM at 0x20000000 (QEMU models 4 MiB
   each). The lengths below are those of a modest real board (an STM32F411-class part: 512 KiB
   flash, 128 KiB RAM), so the link fails if the image would not fit one. The budgets of
   `cargo xtask size` are tighter still: 96 KiB flash, 16 KiB static RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
