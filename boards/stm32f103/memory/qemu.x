/* QEMU's stm32vldiscovery (the `qemu` feature, src/qemu.rs): STM32F100RB, 128 KB flash at
   0x0800_0000, 8 KB SRAM at 0x2000_0000 (QEMU hw/arm/stm32f100_soc.c; ST DS6517). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 128K
  RAM : ORIGIN = 0x20000000, LENGTH = 8K
}
