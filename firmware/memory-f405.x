/* STM32F405RG (QEMU `netduinoplus2`; most F4 flight controllers): 1 MiB of flash at
   0x0800_0000, 128 KiB of SRAM at 0x2000_0000. Its 64 KiB of core-coupled memory (CCM,
   0x1000_0000) is left out: QEMU 7.2 does not model it, and DMA cannot reach it. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
