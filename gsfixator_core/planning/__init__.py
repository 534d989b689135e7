"""The correction over time: where it starts (the frame as its readings hold it), its pace
and trajectory, the struts' readings and changes as the patient delivers them, the limits
along its path, and the clinic's calendar."""
