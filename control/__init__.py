"""davi.control: FXLMS and the study of the controllers."""
