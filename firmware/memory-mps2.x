/* MPS2-AN386 (Cortex-M4F) as emulated by QEMU: 4 MiB of code memory at 0, 4 MiB of RAM at
   0x2000_0000. The issue's budgets (flash ≤ 128 KiB, RAM ≤ 16 KiB) are measured, not linked
   against, because the golden vectors also live in flash. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
