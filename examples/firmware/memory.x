/* Edit for your MCU. This fits all three QEMU boards scripts/embedded-check runs it on:
   the micro:bit (nRF51822: 256 KiB flash, 16 KiB RAM) and MPS2 AN385/AN386. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   : ORIGIN = 0x20000000, LENGTH = 16K
}
