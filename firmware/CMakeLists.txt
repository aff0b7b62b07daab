# Controller firmware: portable core + ports. (Filled by the firmware work.)
