/* ptpip.h - PTP/IP, the network transport of the PTP camera (ptpcam.h)
 *
 * The camera as a DSLR or mirrorless body with a network interface
 * presents itself: a PTP/IP responder (CIPA DC-005) on a TCP port of
 * 127.0.0.1, as libgphoto2's ptpip port drives it. The drop fault closes
 * the connections and refuses new ones for 3 s of wall time.
 */
#ifndef HIL_PTPIP_H
#define HIL_PTPIP_H

#include <stddef.h>

struct ptpcam;
struct ptpcam_wire;

/* Listen on 127.0.0.1:port (1..65535) and fill *w for the responder cam.
 * OGM_OK, or OGM_ERR_IO/NOMEM with the reason in err. */
int ptpip_new(struct ptpcam *cam, int port, struct ptpcam_wire *w, char *err,
              size_t len);

#endif /* HIL_PTPIP_H */
