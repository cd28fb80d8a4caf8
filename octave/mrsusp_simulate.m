function varargout = mrsusp_simulate(varargin)
%MRSUSP_SIMULATE  Simulate the identification experiment, as `mrsusp simulate`.
%   rec = mrsusp_simulate(name, value, ...)
%   rec = mrsusp_simulate(opts)
%
%   The options are those of `mrsusp simulate` (mrsusp simulate --help),
%   with '_' for the CLI's '-', as name/value pairs or one struct: 'protocol'
%   ('paper', 'hold'), 'config', 'hold', 'f_hold', 'settle', 'fs', 'seed',
%   'noise_accel', ...; 'set' takes a struct of parameter overrides
%   (struct('m_s', 460)) and 'params' a parameter file, applied in the order
%   given. The CLI's option tables read them: the same values, ranges and
%   messages. A flag takes true or false; every option that is not a list
%   takes one value (a vector or a cell is refused).
%
%   rec is the recording as a struct, as mrsusp_read returns it: one column
%   per channel, fs, units, metadata (the seed, the simulator's settings),
%   names, source. Save it with save(), or simulate with the CLI's -o.
%
%   Errors have the identifier mrsusp:<status> (mrsusp:EINVAL for a bad
%   option or value) and the library's message, naming the option as
%   written here (f_hold) or the parameter (t_hold).
%
%   Example:
%     rec = mrsusp_simulate('protocol', 'hold', 'hold', 12, 'f_hold', 12, 'seed', 3);
%     plot((0:numel(rec.a_sf) - 1) / rec.fs, rec.a_sf)
%
%   See also MRSUSP_IDENTIFY, MRSUSP_READ.

% The function is the MEX file mrsusp_simulate.mex beside this file (Octave
% and MATLAB call a MEX file before an M-file of the same name in the same
% folder); this file holds its help text, which `help` reads.
error('mrsusp:nomex', ['mrsusp_simulate: the MEX file is missing beside %s.m ', ...
      '(MATLAB: run build_mex)'], mfilename('fullpath'));
end
