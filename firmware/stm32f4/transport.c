/* transport.c - board/transport.h over the USB bulk endpoints (usb.c) */
#include <stddef.h>
#include <stdint.h>

#include "board/transport.h"
#include "internal.h" // usb_read, usb_write_room, usb_write

size_t transport_read(uint8_t *buf, size_t cap)
{
	return usb_read(buf, cap);
}

size_t transport_write_room(void)
{
	return usb_write_room();
}

size_t transport_write(const uint8_t *buf, size_t len)
{
	return usb_write(buf, len);
}
