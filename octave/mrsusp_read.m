function varargout = mrsusp_read(varargin)
%MRSUSP_READ  Read a recording file as `mrsusp identify` reads it.
%   rec = mrsusp_read(path, name, value, ...)
%   rec = mrsusp_read(path, opts)
%
%   Reads CSV and MAT v5/v7.3 files. Options (name/value pairs or one
%   struct): 'fs' (the sample rate [Hz], when the file states none), 'map'
%   (a struct TO -> FROM, or 'TO=FROM' text: renames channels), 'map_file',
%   and the reader's own: 'split_matrix' (MAT: a matrix NAME becomes
%   NAME_1..NAME_k), 'missing' ('refuse', 'drop', 'interpolate'), 'units'
%   ('CH=UNIT,...'), 'keep_units' (no conversion to SI).
%
%   rec is a struct with one field per channel (a column vector; names that
%   are not valid field names have their other characters replaced by '_',
%   and a channel called like one of the fields below gets a trailing '_'):
%     fs        sample rate [Hz]
%     units     struct: channel field -> unit ('' when the file states none)
%     metadata  struct: key -> value (char)
%     names     cell array of the channels' own names, in order
%     source    the file it came from
%
%   Errors have the identifier mrsusp:<status> (mrsusp:EFORMAT, ...) and
%   the library's message, naming the file, line and column, or channel.
%
%   Example:
%     r = mrsusp_read('lab.csv', 'fs', 10000, 'map', struct('F_sa_fr', 'ForceRight'));
%
%   See also MRSUSP_IDENTIFY, MRSUSP_SIMULATE.

% The function is the MEX file mrsusp_read.mex beside this file (Octave and
% MATLAB call a MEX file before an M-file of the same name in the same
% folder); this file holds its help text, which `help` reads.
error('mrsusp:nomex', ['mrsusp_read: the MEX file is missing beside %s.m ', ...
      '(MATLAB: run build_mex)'], mfilename('fullpath'));
end
