/* usbip_attach.c - attach a USB/IP device to the guest's vhci_hcd
 *
 * What `usbip attach -r 127.0.0.1 -b BUSID` does, without the usbip
 * package: connect, OP_REQ_IMPORT the bus id, then hand the connected
 * socket to the kernel through vhci_hcd's sysfs `attach` file ("port
 * sockfd devid speed"), devid = busnum << 16 | devnum from the reply. The
 * kernel keeps its own reference to the socket, so this program exits.
 *
 *   vm_usbip_attach TCP_PORT BUSID VHCI_PORT
 *
 * Exit 0 when attached; 1 with a message otherwise.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

static uint32_t be32(const uint8_t *p)
{
	return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 |
	       (uint32_t)p[2] << 8 | p[3];
}

static int read_all(int fd, uint8_t *b, size_t n)
{
	while (n) {
		ssize_t k = read(fd, b, n);
		if (k <= 0)
			return -1;
		b += k;
		n -= (size_t)k;
	}
	return 0;
}

int main(int argc, char **argv)
{
	struct sockaddr_in a = {.sin_family = AF_INET};
	uint8_t req[40] = {0x01, 0x11, 0x80, 0x03}, rep[8 + 312];
	FILE *f;
	int fd;

	if (argc != 4) {
		fprintf(stderr, "usage: %s TCP_PORT BUSID VHCI_PORT\n",
		        argv[0]);
		return 2;
	}
	a.sin_port = htons((uint16_t)atoi(argv[1]));
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	fd = socket(AF_INET, SOCK_STREAM, 0);
	if (fd < 0 || connect(fd, (struct sockaddr *)&a, sizeof a)) {
		fprintf(stderr, "usbip_attach: connect 127.0.0.1:%s: %s\n",
		        argv[1], strerror(errno));
		return 1;
	}
	snprintf((char *)req + 8, 32, "%s", argv[2]);
	if (write(fd, req, sizeof req) != (ssize_t)sizeof req ||
	    read_all(fd, rep, 8)) {
		fprintf(stderr, "usbip_attach: import request failed\n");
		return 1;
	}
	if (be32(rep + 4) != 0 || read_all(fd, rep + 8, 312)) {
		fprintf(stderr, "usbip_attach: import of %s refused (%u)\n",
		        argv[2], be32(rep + 4));
		return 1;
	}
	f = fopen("/sys/devices/platform/vhci_hcd.0/attach", "w");
	if (!f) {
		fprintf(stderr, "usbip_attach: vhci_hcd attach: %s\n",
		        strerror(errno));
		return 1;
	}
	/* record: busnum at 288, devnum at 292, speed at 296 */
	fprintf(f, "%s %d %u %u\n", argv[3], fd,
	        be32(rep + 8 + 288) << 16 | be32(rep + 8 + 292),
	        be32(rep + 8 + 296));
	if (fclose(f)) {
		fprintf(stderr, "usbip_attach: writing attach: %s\n",
		        strerror(errno));
		return 1;
	}
	printf("attached %s on vhci port %s\n", argv[2], argv[3]);
	return 0;
}
