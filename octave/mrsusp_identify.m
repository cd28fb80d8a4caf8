function varargout = mrsusp_identify(varargin)
%MRSUSP_IDENTIFY  Identify the paths of a recording, as `mrsusp identify`.
%   res = mrsusp_identify(rec_or_path, name, value, ...)
%   res = mrsusp_identify(rec_or_path, opts)
%
%   rec_or_path is a recording (one struct, as mrsusp_read and
%   mrsusp_simulate return: a real column per channel and fs [Hz]; a struct
%   without fs takes the option 'fs') or a file name (CSV, MAT v5/v7.3).
%   The options are those of `mrsusp identify` (mrsusp identify --help),
%   with '_' for '-', as name/value pairs or one struct: 'inputs' (default
%   {'F_mr_fr', 'F_mr_fl'}), 'output' or 'outputs' (any number, one pass),
%   'window_length', 'window_start', 'f0', 'nperseg', 'band', ... and 'o'
%   (or 'out') for a result folder as -o DIR (frf.csv, summary.json, the
%   figures). For a file also mrsusp_read's options ('fs', 'map',
%   'map_file', 'split_matrix', 'missing', 'units', 'keep_units').
%   Options that take a list ('inputs', 'outputs', 'band') take a cell array
%   of char or a vector; 'set' and 'map' a struct; every other option one
%   value (a number or a char row): a vector or a cell is refused.
%
%   res is a struct:
%     f_hz           nf x 1 frequencies [Hz]
%     H              nf x p x m complex: H(k, o, b) from input b to output o
%     coherence      nf x p multiple coherence of each output
%     valid, removed nf x 1 logical (well conditioned; in a removed band)
%     cond           nf x 1 condition number of the input spectral matrix
%     psd_inputs, psd_outputs   nf x m, nf x p (after harmonic removal)
%     inputs, outputs, input_units, output_units   cell arrays ('' unknown)
%     fs, window ([start length] s), f0_hz, removed_bands_hz (nb x 2)
%     summary        summary.json as a struct (jsondecode): the CLI's numbers
%
%   Errors have the identifier mrsusp:<status> (mrsusp:EINVAL for a bad
%   option or value) and the library's message, naming the file, channel or
%   option at fault (options as written here: window_length, o).
%
%   Example:
%     rec = mrsusp_simulate('protocol', 'hold', 'hold', 12, 'fs', 2000, 'seed', 3);
%     res = mrsusp_identify(rec, 'window_length', 10);
%     semilogy(res.f_hz, abs(squeeze(res.H(:, 1, :))))
%
%   See also MRSUSP_READ, MRSUSP_SIMULATE.

% The function is the MEX file mrsusp_identify.mex beside this file (Octave
% and MATLAB call a MEX file before an M-file of the same name in the same
% folder); this file holds its help text, which `help` reads.
error('mrsusp:nomex', ['mrsusp_identify: the MEX file is missing beside %s.m ', ...
      '(MATLAB: run build_mex)'], mfilename('fullpath'));
end
