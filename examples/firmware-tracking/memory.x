/* QEMU mps2-an386 (Cortex-M4): 4 MiB SSRAM1 for code, 4 MiB SSRAM2 for data. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
