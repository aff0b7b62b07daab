# ogm-sim: the HIL harness. (Filled by the HIL work.)
