# Python and Octave/MATLAB interfaces (filled in below).
